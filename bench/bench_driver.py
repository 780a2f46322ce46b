"""Does the fake driver keep real time? Free-space pushes over DDS, idle and with a CPU hog.

Starts ``fake_pioneer_driver`` as its own process with the shipped configuration (odom at
10 Hz, a camera shot every second), then from a client in this process
(:class:`pioneer_push_predictor.ros.drive_probe.DriveProbe`) pushes ``--pushes`` times:
robot at the origin, a cylinder 1 m ahead (never touched), ``cmd_vel`` 0.1 m/s at 20 Hz
for 4 s by the wall clock, then a zero twist. Each push is compared with the 0.3 m/s²
ramp (0.383 m at the stop instant, 0.400 m at rest). Then the same with every core busy
(a bounded busy loop per core, ``--hog-workers``, each in a session of its own as another
program's would be: the kernel's autogroup shares a busy machine between sessions). Writes
JSON, with how busy the machine's cores were during each condition.

    PYTHONPATH=$PWD python bench/bench_driver.py --out bench/results/driver.json
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_report import machine, write_report

TIMEOUT_S = 60.0


def _summary(rows: list[dict]) -> dict:
    def stat(key: str) -> dict:
        a = np.array([r[key] for r in rows])
        return {"median": float(np.median(a)), "min": float(a.min()), "max": float(a.max())}

    keys = ("distance_at_stop", "error_at_stop", "distance_at_rest", "error_at_rest",
            "odom_rate_hz", "odom_stamp_rate_hz", "odom_max_gap_s")  # fmt: skip
    return {"n": len(rows), **{k: stat(k) for k in keys}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pushes", type=int, default=5, help="pushes per condition")
    parser.add_argument("--hog-workers", type=int, default=os.cpu_count() or 2)
    parser.add_argument("--conditions", nargs="+", default=["idle", "busy"],
                        choices=["idle", "busy"])  # fmt: skip
    parser.add_argument("--out", type=Path, default=Path("bench/results/driver.json"))
    args = parser.parse_args()

    from pioneer_push_predictor.ros.drive_probe import DriveProbe
    from pioneer_push_predictor.ros.processes import driver_with_client
    from pioneer_push_predictor.soak import CpuHog, cpu_seconds, machine_cpu_ticks

    results: dict = {}
    with driver_with_client("bench_driver") as (driver, client):
        probe = DriveProbe(client)
        probe.wait_ready(TIMEOUT_S)
        for condition in args.conditions:
            workers = args.hog_workers if condition == "busy" else 0
            bound = args.pushes * 20.0 + 30.0
            rows = []
            with CpuHog(workers, bound, own_sessions=True) as hog:
                cpu0, t0 = cpu_seconds(driver.pid), time.monotonic()
                machine0 = machine_cpu_ticks()
                for k in range(args.pushes):
                    m = probe.push()
                    rows.append(m.to_dict())
                    print(
                        f"{condition:>4} push {k + 1}/{args.pushes}: {m.distance_at_stop:.4f} m "
                        f"at the stop ({100 * m.error_at_stop:+.1f} % of "
                        f"{m.expected_at_stop:.4f}), {m.distance_at_rest:.4f} m at rest "
                        f"({100 * m.error_at_rest:+.1f} %), odom "
                        f"{m.odom_rate_hz:.2f} Hz (stamps {m.odom_stamp_rate_hz:.2f} Hz), "
                        f"longest gap {1000 * m.odom_max_gap_s:.0f} ms; driver max lag "
                        f"{float(m.driver.get('max_lag', 'nan')) * 1000:.0f} ms, "
                        f"{hog.running()} hog(s) running",
                        flush=True,
                    )
                driver_cpu = (cpu_seconds(driver.pid) - cpu0) / (time.monotonic() - t0)
                busy, total = (b - a for a, b in zip(machine0, machine_cpu_ticks(), strict=True))
            results[condition] = {
                "hog_workers": workers,
                "driver_cpu_fraction": driver_cpu,
                "machine_busy": busy / total if total > 0 else None,
                "summary": _summary(rows),
                "pushes": rows,
            }
    report = {
        "what": "free-space pushes (0.1 m/s, 20 Hz, 4 s by the wall clock) through a "
        "fake_pioneer_driver process over DDS vs the 0.3 m/s^2 ramp",
        "command": "PYTHONPATH=$PWD python bench/bench_driver.py " + " ".join(sys.argv[1:]),
        "machine": machine(load_average_at_end=[round(v, 2) for v in os.getloadavg()]),
        "results": results,
    }
    write_report(args.out, report, "bench_driver")


if __name__ == "__main__":
    main()
