"""What a soak run measured, checked against its targets (pure, no ROS).

:class:`SoakTargets` are the pass marks (0 failed calls, at least so many calls, resets
and pushes, RSS growth per node, drift of simulated vs wall time); :class:`SoakReport`
holds the counts, latencies, the driver's clock and each node's memory, says which targets
were missed (:meth:`SoakReport.misses`) and renders itself as Markdown and JSON.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

MB = 1024 * 1024


@dataclass(frozen=True)
class SoakTargets:
    """Pass marks. ``max_rss_growth_mb`` per node; ``max_drift``: relative (0.01 = 1 %)."""

    min_predict_calls: int = 300
    min_resets: int = 60
    min_pushes: int = 60
    max_failed: int = 0
    max_rss_growth_mb: float = 50.0
    max_drift: float = 0.01


def percentiles(values: list[float], ps=(50, 90, 99)) -> dict[str, float]:
    """``{"p50": …, "p90": …, "p99": …, "max": …, "n": …}`` of ``values`` (NaN when empty)."""
    a = np.asarray(values, dtype=np.float64)
    out = {f"p{p}": float(np.percentile(a, p)) if len(a) else math.nan for p in ps}
    out["max"] = float(a.max()) if len(a) else math.nan
    out["n"] = len(a)
    return out


@dataclass
class Counter:
    """Outcomes of one kind of call: ``ok``, refusals by reason, ``failed`` with examples."""

    ok: int = 0
    refused: dict[str, int] = field(default_factory=dict)
    failed: int = 0
    failures: list[str] = field(default_factory=list)
    latencies: list[float] = field(default_factory=list)

    @property
    def total(self) -> int:
        return self.ok + sum(self.refused.values()) + self.failed

    def refuse(self, reason: str) -> None:
        self.refused[reason] = self.refused.get(reason, 0) + 1

    def fail(self, what: str, keep: int = 20) -> None:
        self.failed += 1
        if len(self.failures) < keep:
            self.failures.append(what)

    def summary(self) -> dict:
        return {"total": self.total, "ok": self.ok, "refused": dict(self.refused),
                "failed": self.failed, "failures": list(self.failures),
                "latency_s": percentiles(self.latencies)}  # fmt: skip


@dataclass(frozen=True)
class ClockSample:
    """The driver's simulated and steady clocks (s since it started) at one moment."""

    sim_time: float
    steady_time: float
    dropped: float = 0.0
    max_lag: float = 0.0


def drift(first: ClockSample, last: ClockSample, real_time_factor: float = 1.0) -> float:
    """Relative drift of simulated vs steady time between two samples (−0.01: 1 % slow)."""
    steady = last.steady_time - first.steady_time
    if steady <= 0.0:
        return math.nan
    return (last.sim_time - first.sim_time) / (steady * real_time_factor) - 1.0


@dataclass
class SoakReport:
    """One soak run (see the module docstring); sizes in bytes, times in seconds."""

    command: str
    duration_s: float
    clients: int
    hog_workers: int
    predict: Counter = field(default_factory=Counter)
    resets: Counter = field(default_factory=Counter)
    pushes: Counter = field(default_factory=Counter)
    clock: list[ClockSample] = field(default_factory=list)
    rss_cold: dict[str, int] = field(default_factory=dict)
    rss_start: dict[str, int] = field(default_factory=dict)
    rss_samples: dict[str, list[tuple[float, int]]] = field(default_factory=dict)
    rss_end: dict[str, int] = field(default_factory=dict)
    nodes_alive_at_end: dict[str, bool] = field(default_factory=dict)
    load_average: list[float] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    targets: SoakTargets = field(default_factory=SoakTargets)
    #: Where the time went: CPU seconds of each process (the nodes, ``cpu_hog``, ``soak``)
    #: over ``load_wall_s`` wall seconds of load; the predictor's own ``compute_time`` of
    #: every answered ``predict_push``; seconds of each phase of the scenario loop
    #: (``reset``, ``features``, ``predict``, ``push``).
    cpu_s: dict[str, float] = field(default_factory=dict)
    load_wall_s: float = 0.0
    #: Fraction of all cores' time that was busy during the load (``/proc/stat``; NaN when
    #: not measured): how loaded the machine was, the hog, the chain and other jobs together.
    machine_busy: float = math.nan
    compute_times: list[float] = field(default_factory=list)
    phases: dict[str, list[float]] = field(default_factory=dict)

    def phase(self, name: str, seconds: float) -> None:
        self.phases.setdefault(name, []).append(float(seconds))

    def cpu_cores(self) -> dict[str, float]:
        """Mean cores each process used during the load (CPU seconds / wall seconds)."""
        if self.load_wall_s <= 0.0:
            return {}
        return {n: v / self.load_wall_s for n, v in self.cpu_s.items()}

    @property
    def drift(self) -> float:
        if len(self.clock) < 2:
            return math.nan
        return drift(self.clock[0], self.clock[-1])

    def rss_growth_mb(self) -> dict[str, float]:
        return {n: (self.rss_end[n] - self.rss_start[n]) / MB
                for n in self.rss_start if n in self.rss_end}  # fmt: skip

    def misses(self) -> list[str]:
        """Targets not met, one line each (empty: every target met)."""
        t = self.targets
        out = []
        failed = self.predict.failed + self.resets.failed + self.pushes.failed
        if failed > t.max_failed:
            out.append(f"{failed} failed calls (predict {self.predict.failed}, reset "
                       f"{self.resets.failed}, push {self.pushes.failed})")  # fmt: skip
        for name, counter, least in (("predict_push calls", self.predict, t.min_predict_calls),
                                     ("resets", self.resets, t.min_resets),
                                     ("executed pushes", self.pushes, t.min_pushes)):  # fmt: skip
            done = counter.ok if counter is not self.predict else counter.total
            if done < least:
                out.append(f"{done} {name}, fewer than {least}")
        for node, growth in self.rss_growth_mb().items():
            if growth > t.max_rss_growth_mb:
                out.append(f"{node} grew by {growth:.1f} MB (more than {t.max_rss_growth_mb:g})")
        for node, alive in self.nodes_alive_at_end.items():
            if not alive:
                out.append(f"{node} died during the soak")
        d = self.drift
        if not (abs(d) < t.max_drift):
            out.append(f"simulated time drifted {100 * d:+.2f} % from the wall clock")
        return out

    def to_dict(self) -> dict:
        return {
            "command": self.command,
            "duration_s": self.duration_s,
            "clients": self.clients,
            "hog_workers": self.hog_workers,
            "predict_push": self.predict.summary(),
            "resets": self.resets.summary(),
            "pushes": self.pushes.summary(),
            "drift": self.drift,
            "clock": {
                "first": asdict(self.clock[0]) if self.clock else None,
                "last": asdict(self.clock[-1]) if self.clock else None,
                "samples": len(self.clock),
            },
            "rss_mb": {
                n: {"start": self.rss_start[n] / MB, "end": self.rss_end.get(n, math.nan) / MB}
                for n in self.rss_start
            },
            "rss_growth_mb": self.rss_growth_mb(),
            "rss_cold_mb": {n: v / MB for n, v in self.rss_cold.items()},
            "rss_samples_mb": {
                n: [(round(t, 1), round(v / MB, 1)) for t, v in samples]
                for n, samples in self.rss_samples.items()
            },
            "nodes_alive_at_end": self.nodes_alive_at_end,
            "load_average": self.load_average,
            "cpu_s": self.cpu_s,
            "load_wall_s": self.load_wall_s,
            "machine_busy": self.machine_busy,
            "cpu_cores": self.cpu_cores(),
            "compute_time_s": percentiles(self.compute_times),
            "scenario_phases_s": {n: percentiles(v) for n, v in self.phases.items()},
            "targets": asdict(self.targets),
            "misses": self.misses(),
            "notes": self.notes,
        }

    def _time_lines(self) -> list[str]:
        """Where the time went: CPU per process, the predictor's compute time, the phases."""
        lines: list[str] = []
        cores = self.cpu_cores()
        if cores:
            busy = ("" if math.isnan(self.machine_busy)
                    else f"; the machine's cores were busy {100 * self.machine_busy:.1f} % "
                         "of the time")  # fmt: skip
            lines += ["", f"CPU during the {self.load_wall_s:.0f} s of load (mean cores"
                      f"{busy}):",
                      "", "| process | CPU s | cores |", "|---|---|---|"]  # fmt: skip
            for n, v in sorted(cores.items(), key=lambda kv: -kv[1]):
                lines.append(f"| {n} | {self.cpu_s[n]:.1f} | {v:.2f} |")
        if self.compute_times:
            c = percentiles(self.compute_times)
            lines += ["", f"predict_push compute_time (the predictor's search, s): p50 "
                      f"{c['p50']:.3f}, p90 {c['p90']:.3f}, p99 {c['p99']:.3f} "
                      f"(n = {c['n']})."]  # fmt: skip
        if self.phases:
            parts = [f"{n} p50 {percentiles(v)['p50']:.2f} (max {max(v):.2f})"
                     for n, v in self.phases.items()]  # fmt: skip
            lines += ["", "Scenario loop, seconds per phase: " + ", ".join(parts) + "."]
        return lines

    def markdown(self) -> str:
        lat = self.predict.summary()["latency_s"]
        last = self.clock[-1] if self.clock else None
        lines = [
            "# Soak: the whole chain under load",
            "",
            f"Command: `{self.command}`",
            "",
            f"{self.duration_s:.0f} s, {self.clients} predict_push clients, a CPU hog of "
            f"{self.hog_workers} busy loop(s), each in a session of its own; load average "
            f"(1/5/15 min) at the end "
            f"{', '.join(f'{v:.2f}' for v in self.load_average)}.",
            "",
            "| calls | total | ok | refused | failed |",
            "|---|---|---|---|---|",
        ]
        for name, c in (("predict_push", self.predict), ("reset", self.resets),
                        ("execute_push", self.pushes)):  # fmt: skip
            refused = ", ".join(f"{k} {v}" for k, v in sorted(c.refused.items())) or "0"
            lines.append(f"| {name} | {c.total} | {c.ok} | {refused} | {c.failed} |")
        lines += [
            "",
            f"predict_push round trip (s): p50 {lat['p50']:.3f}, p90 {lat['p90']:.3f}, "
            f"p99 {lat['p99']:.3f}, max {lat['max']:.3f} (n = {lat['n']}).",
            "",
            f"Simulated vs wall time: drift {100 * self.drift:+.3f} % over the run"
            + (
                f"; the driver's largest lag {1000 * last.max_lag:.0f} ms, time given up "
                f"{last.dropped:.2f} s."
                if last
                else "."
            ),
            "",
            "RSS: after start-up (cold), after the warm-up (start), at the end, and over the run "
            "(every sample, MB):",
            "",
            "| node | cold | start | end | growth | samples |",
            "|---|---|---|---|---|---|",
        ]
        growth = self.rss_growth_mb()
        for n in self.rss_start:
            end = self.rss_end.get(n)
            cold = self.rss_cold.get(n)
            samples = " ".join(f"{v / MB:.0f}" for _, v in self.rss_samples.get(n, []))
            lines.append(f"| {n} | {'—' if cold is None else f'{cold / MB:.1f}'} | "
                         f"{self.rss_start[n] / MB:.1f} | "
                         f"{'—' if end is None else f'{end / MB:.1f}'} | "
                         f"{growth.get(n, math.nan):+.1f} | {samples} |")  # fmt: skip
        lines += self._time_lines()
        misses = self.misses()
        lines += ["", "Targets: " + ("all met." if not misses else "MISSED: " + "; ".join(misses))]
        failures = self.predict.failures + self.resets.failures + self.pushes.failures
        if failures:
            lines += ["", "Failures (first ones):", *[f"- {f}" for f in failures[:20]]]
        if self.notes:
            lines += ["", *[f"- {n}" for n in self.notes]]
        return "\n".join(lines) + "\n"
