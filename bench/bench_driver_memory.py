"""The fake driver's resident memory over many resets (each one renders a camera shot).

Starts ``fake_pioneer_driver`` as its own process with the shipped configuration, resets
it ``--resets`` times (four library objects in turn, a new yaw each time, the robot where
the camera sees the object) and reads its RSS from ``/proc`` every ``--every`` resets.
Writes JSON: the samples, their range and the slope of a straight line through them.

    PYTHONPATH=$PWD python bench/bench_driver_memory.py --out bench/results/driver_memory.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

OBJECTS = ("test_cube", "cuboid", "cylinder", "triangular_prism")
TIMEOUT_S = 60.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resets", type=int, default=80)
    parser.add_argument("--every", type=int, default=10)
    parser.add_argument("--out", type=Path, default=Path("bench/results/driver_memory.json"))
    args = parser.parse_args()

    from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
    from pioneer_push_predictor.ros.client import Service
    from pioneer_push_predictor.ros.errors import RosError
    from pioneer_push_predictor.ros.processes import driver_with_client
    from pioneer_push_predictor.sim import viewing_pose
    from pioneer_push_predictor.soak import rss_bytes

    samples = []
    with driver_with_client("bench_driver_memory") as (driver, client):
        if not client.wait_for_server(Service.RESET, TIMEOUT_S):
            sys.exit("bench_driver_memory: the driver did not come up")
        for k in range(args.resets + 1):
            pose = make_pose([1.2, 0.0, 0.0], quat_from_yaw(0.3 * k))
            try:
                client.reset(OBJECTS[k % len(OBJECTS)], pose, viewing_pose(pose, heading=0.0),
                             friction=0.25, seed=k, timeout=TIMEOUT_S)  # fmt: skip
            except RosError as err:
                print(f"reset {k:4d}: {err}", flush=True)
            time.sleep(0.6)  # the shot renders
            if k % args.every == 0:
                samples.append((k, rss_bytes(driver.pid) / 2**20))
                print(f"reset {k:4d}: RSS {samples[-1][1]:.1f} MB", flush=True)
    k, mb = np.array(samples).T
    slope = float(np.polyfit(k, mb, 1)[0]) if len(k) > 1 else float("nan")
    report = {
        "what": "fake_pioneer_driver RSS (MB) over resets, each with a camera shot",
        "command": "PYTHONPATH=$PWD python bench/bench_driver_memory.py " + " ".join(sys.argv[1:]),
        "samples": [{"reset": int(a), "rss_mb": float(b)} for a, b in samples],
        "min_mb": float(mb.min()),
        "max_mb": float(mb.max()),
        "slope_mb_per_100_resets": 100.0 * slope,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"bench_driver_memory: {mb.min():.0f}–{mb.max():.0f} MB, slope "
          f"{100 * slope:+.1f} MB per 100 resets; wrote {args.out}")  # fmt: skip


if __name__ == "__main__":
    main()
