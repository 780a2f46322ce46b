"""The benchmarks in one place: ``bench/results/summary.json`` and ``summary.md``.

Runs last in ``make bench`` (``bench/*.py`` in name order: ``bench_*`` first). Collects
what the other scripts wrote under ``bench/results/`` — prediction latency (default vs the
paper's budget; at a trained and an untrained action), the physics and hybrid predictors,
features per second, rollouts per second, the service round trip — each
as a median and a spread over repeated runs, and describes the machine.

    PYTHONPATH=$PWD python bench/summary.py
"""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def machine() -> dict:
    cpu = platform.processor() or platform.machine()
    mem = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                mem = f"{int(line.split()[1]) / 1e6:.1f} GB"
                break
    except OSError:
        pass
    versions = {}
    for mod in ("numpy", "scipy", "mujoco"):
        try:
            versions[mod] = __import__(mod).__version__
        except ImportError:
            versions[mod] = "missing"
    return {
        "cpu": cpu,
        "cores_visible": os.cpu_count(),
        "memory": mem,
        "os": platform.platform(),
        "python": platform.python_version(),
        **versions,
    }


def _load(name: str) -> dict | None:
    path = RESULTS / name
    return json.loads(path.read_text(encoding="utf-8")) if path.exists() else None


def _latency(report: dict) -> dict:
    """Per (budget / predictor) of a ``bench_predictor.py`` report: seconds per prediction
    with the shot's query density cached (median, p10, p90, n) and with a fresh one."""
    return {
        key: {
            "median": r["seconds_cached_query_density"]["median"],
            "p10": r["seconds_cached_query_density"]["p10"],
            "p90": r["seconds_cached_query_density"]["p90"],
            "n": r["seconds_cached_query_density"]["n"],
            "with_query_density_median": r["seconds_with_query_density"]["median"],
        }
        for key, r in report["results"].items()
    }


def collect() -> dict:
    out: dict = {
        "machine": machine(),
        "written": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }
    pred = _load("predictor.json")
    if pred:
        out["prediction_latency_s"] = _latency(pred)
        out["prediction_latency_what"] = pred.get("what", "")
    for name, key in (("unseen_0.15_-15_2", "untrained"), ("trained_turn_left", "trained")):
        act = _load(f"actions/{name}.json")
        if act:
            out.setdefault("action_latency_s", {})[key] = _latency(act)
    physics = {}
    for name in ("physics.json", "physics_2_threads.json"):
        ph = _load(name)
        if ph:
            physics[str(ph["settings"].get("threads", 1))] = {
                "yardstick_push_cpu_s": ph["reference_world_push_cpu_s"]["median"],
                **{k: {"cpu_median": r["cpu_s"]["median"], "cpu_p90": r["cpu_s"]["p90"],
                       "wall_median": r["wall_s"]["median"], "n": r["cpu_s"]["n"]}
                   for k, r in ph["rows"].items()},
            }  # fmt: skip
    if physics:
        out["physics_latency_s"] = physics
    feats = _load("features.json")
    if feats:
        out["features"] = {
            name: {
                "features": c["features"],
                "extract_median_s": c["extract_features"]["median_s"],
                "extract_p10_s": c["extract_features"]["p10_s"],
                "extract_p90_s": c["extract_features"]["p90_s"],
                "features_per_second": c["features"] / c["extract_features"]["median_s"],
                "clouds_per_second": 1.0 / c["extract_features"]["median_s"],
                "n": c["extract_features"]["repeats"],
            }
            for name, c in feats["cases"].items()
        }
    world = _load("bench_world.json")
    if world:
        out["rollouts"] = {
            name: {
                "push_4s_cpu_median_s": r["push_4s_cpu_s"]["median"],
                "push_4s_cpu_min_s": r["push_4s_cpu_s"]["min"],
                "push_4s_cpu_max_s": r["push_4s_cpu_s"]["max"],
                "rollouts_per_cpu_second": 1.0 / r["push_4s_cpu_s"]["median"],
                "n": r["push_4s_cpu_s"]["n"],
            }
            for name, r in world.items()
            if "push_4s_cpu_s" in r
        }
    service = _load("service.json")
    if service:
        out["service_round_trip"] = {k: v for k, v in service.items() if k not in ("machine",)}
    driver = _load("driver.json")
    if driver:
        out["driver_real_time"] = {
            "command": driver.get("command", ""),
            "load_average_at_end": driver.get("machine", {}).get("load_average_at_end"),
            **{c: {"hog_workers": r["hog_workers"], **r["summary"]}
               for c, r in driver["results"].items()},
        }  # fmt: skip
    memory = _load("driver_memory.json")
    if memory:
        out["driver_memory"] = {k: memory[k] for k in ("command", "min_mb", "max_mb",
                                                       "slope_mb_per_100_resets")}  # fmt: skip
    soak = _load("soak/soak.json")
    if soak:
        out["soak"] = {k: soak[k] for k in ("command", "duration_s", "drift", "rss_growth_mb",
                                            "misses")}  # fmt: skip
        out["soak"]["predict_push"] = soak["predict_push"]
    return out


def markdown(s: dict) -> str:
    m = s["machine"]
    lines = [
        "# Benchmarks (`make bench`)",
        "",
        f"Machine: {m['cpu']}, {m['cores_visible']} cores visible, {m['memory']}, {m['os']};"
        f" Python {m['python']}, numpy {m['numpy']}, scipy {m['scipy']}, mujoco {m['mujoco']}."
        f" Written {s['written']}.",
        "",
    ]
    if "prediction_latency_s" in s:
        lines += [
            "## Prediction latency (s, one core, query density cached)",
            "",
            s.get("prediction_latency_what", ""),
            "",
            "| budget / predictor | median | p10 | p90 | n | with a fresh query density |",
            "|---|---|---|---|---|---|",
        ]
        for k, r in s["prediction_latency_s"].items():
            lines.append(
                f"| {k} | {r['median']:.3f} | {r['p10']:.3f} | {r['p90']:.3f} | {r['n']} "
                f"| {r['with_query_density_median']:.3f} |"
            )
        lines.append("")
    for kind, rows in s.get("action_latency_s", {}).items():
        action = "0.15 m/s, −15°/s, 2 s" if kind == "untrained" else "0.1 m/s, +10°/s, 4 s"
        lines += [
            f"## Prediction latency at {'an' if kind[0] in 'aeiou' else 'a'} {kind} action "
            f"({action}; s, one core)",
            "",
            "| budget / predictor | median | p10 | p90 | n | with a fresh query density |",
            "|---|---|---|---|---|---|",
        ]
        for k, r in rows.items():
            lines.append(
                f"| {k} | {r['median']:.3f} | {r['p10']:.3f} | {r['p90']:.3f} | {r['n']} "
                f"| {r['with_query_density_median']:.3f} |"
            )
        lines.append("")
    if "physics_latency_s" in s:
        lines += [
            "## Physics and hybrid predictors (s per prediction, `bench_physics.py`)",
            "",
            "| rollout threads | world / predictor | CPU median | CPU p90 | wall median | n "
            "| yardstick push CPU s |",
            "|---|---|---|---|---|---|---|",
        ]
        for threads, rows in s["physics_latency_s"].items():
            stick = rows["yardstick_push_cpu_s"]
            for k, r in rows.items():
                if k == "yardstick_push_cpu_s":
                    continue
                lines.append(
                    f"| {threads} | {k} | {r['cpu_median']:.3f} | {r['cpu_p90']:.3f} "
                    f"| {r['wall_median']:.3f} | {r['n']} | {stick:.3f} |"
                )
        lines.append("")
    if "features" in s:
        lines += [
            "## Surface features from a 640×480 cloud (one core)",
            "",
            "| shot | features | median s (p10–p90) | features/s | clouds/s | n |",
            "|---|---|---|---|---|---|",
        ]
        for k, r in s["features"].items():
            lines.append(
                f"| {k} | {r['features']} | {r['extract_median_s']:.3f} "
                f"({r['extract_p10_s']:.3f}–{r['extract_p90_s']:.3f}) "
                f"| {r['features_per_second']:.0f} | {r['clouds_per_second']:.1f} | {r['n']} |"
            )
        lines.append("")
    if "rollouts" in s:
        lines += [
            "## MuJoCo rollouts (a 4 s push, CPU time)",
            "",
            "| object | median ms (min–max) | rollouts per CPU s | n |",
            "|---|---|---|---|",
        ]
        for k, r in s["rollouts"].items():
            lines.append(
                f"| {k} | {1e3 * r['push_4s_cpu_median_s']:.1f} "
                f"({1e3 * r['push_4s_cpu_min_s']:.1f}–{1e3 * r['push_4s_cpu_max_s']:.1f}) "
                f"| {r['rollouts_per_cpu_second']:.1f} | {r['n']} |"
            )
        lines.append("")
    if "service_round_trip" in s:
        svc = s["service_round_trip"]
        lines += [
            "## `/predict_push` round trip through a predictor_node process",
            "",
            f"{svc.get('what', '')}; model: {svc.get('model_kind', '')}"
            f" ({Path(str(svc.get('model', ''))).name}), budget {svc.get('budget', '')}.",
            "",
            "| measurement | round trip p50 ms | p95 ms | p99 ms | min ms "
            "| in the predictor p50 ms | n | errors |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for k, r in svc.get("results", {}).items():
            rt, ct = r["round_trip_s"], r["compute_time_s"]
            lines.append(
                f"| {k} | {1e3 * rt['p50']:.1f} | {1e3 * rt['p95']:.1f} "
                f"| {1e3 * rt.get('p99', float('nan')):.1f} | {1e3 * rt['min']:.1f} "
                f"| {1e3 * ct['p50']:.1f} | {rt['n']} | {r.get('errors', '')} |"
            )
        lines.append("")
    if "driver_real_time" in s:
        d = s["driver_real_time"]
        lines += [
            "## The fake driver keeps real time (free-space 4 s pushes at 0.1 m/s over DDS)",
            "",
            f"`{d['command']}`; the ramp model: 0.383 m at the stop, 0.400 m at rest; load "
            f"average at the end {d.get('load_average_at_end')}.",
            "",
            "| condition | hog | n | at the stop: error median (min…max) | at rest | odom Hz "
            "received (min) | odom Hz by stamps | longest odom gap s |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for c in ("idle", "busy"):
            if c not in d:
                continue
            r = d[c]
            stop = r["error_at_stop"]
            lines.append(
                f"| {c} | {r['hog_workers']} | {r['n']} "
                f"| {100 * stop['median']:+.2f} % ({100 * stop['min']:+.2f}"
                f"…{100 * stop['max']:+.2f}) "
                f"| {100 * r['error_at_rest']['median']:+.2f} % "
                f"| {r['odom_rate_hz']['median']:.2f} ({r['odom_rate_hz']['min']:.2f}) "
                f"| {r['odom_stamp_rate_hz']['median']:.2f} | {r['odom_max_gap_s']['max']:.3f} |"
            )
        lines.append("")
    if "driver_memory" in s:
        m = s["driver_memory"]
        lines += [
            "## The fake driver's memory over resets",
            "",
            f"`{m['command']}`: RSS {m['min_mb']:.0f}–{m['max_mb']:.0f} MB, slope "
            f"{m['slope_mb_per_100_resets']:+.1f} MB per 100 resets.",
            "",
        ]
    if "soak" in s:
        k = s["soak"]
        lat = k["predict_push"]["latency_s"]
        lines += [
            "## Soak (bench/results/soak/soak.md)",
            "",
            f"`{k['command']}`: {k['predict_push']['total']} predict_push calls, "
            f"{k['predict_push']['failed']} failed; p50/p99 {lat['p50']:.3f}/{lat['p99']:.3f} s; "
            f"drift {100 * k['drift']:+.3f} %; targets "
            + ("met." if not k["misses"] else "missed: " + "; ".join(k["misses"])),
            "",
        ]
    return "\n".join(lines)


def main() -> int:
    summary = collect()
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    (RESULTS / "summary.md").write_text(markdown(summary), encoding="utf-8")
    print(markdown(summary))
    print(f"wrote {RESULTS / 'summary.json'} and summary.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
