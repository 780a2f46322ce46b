"""Benchmark of the simulated world: a 4 s push, one camera cloud, the driver's free run.

Prints a table and writes ``bench/results/bench_world.json`` (median and spread over
repeats; CPU seconds for pushes, wall seconds for clouds and the free-running driver core).
Run: ``make bench`` or ``python bench/bench_world.py [--repeats N] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from pioneer_push_predictor.geometry import make_pose
from pioneer_push_predictor.sim import World, contact_faces, robot_pose_for_contact, viewing_pose
from pioneer_push_predictor.sim.world import CONTROL_DT


def _stats(samples: list[float]) -> dict:
    a = np.asarray(samples)
    return {
        "median": float(np.median(a)),
        "min": float(a.min()),
        "max": float(a.max()),
        "n": len(a),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--out", type=Path, default=Path("bench/results/bench_world.json"))
    args = parser.parse_args()
    results: dict[str, dict[str, Any]] = {}
    for name in ("training_cube", "l_prism", "cylinder"):
        world = World.from_object(name)
        obj = make_pose([1.0, 0.0, 0.0])
        face = contact_faces(world.spec)[0]
        start = robot_pose_for_contact(obj, face, "front")
        world.push(start, obj, [0.1, 0.0], 4.0, rng=0)  # warm-up
        push = []
        for i in range(args.repeats):
            t = time.process_time()
            world.push(start, obj, [0.1, 0.0], 4.0, rng=i)
            push.append(time.process_time() - t)
        world.place(viewing_pose(obj, 0.0), obj, 0.25)
        cloud = []
        for i in range(args.repeats):
            t = time.perf_counter()
            world.depth_cloud(rng=i)
            cloud.append(time.perf_counter() - t)
        results[name] = {
            "push_4s_cpu_s": _stats(push),
            "cloud_wall_s": _stats(cloud),
            "rollouts_per_cpu_second": 1.0 / float(np.median(push)),
        }
    # The driver's physics running free (no camera, as with camera_rate 0): sim s per wall s.
    world = World.from_object("training_cube")
    world.place(make_pose([0, 0, 0]), make_pose([1.0, 0, 0]), 0.25)
    world.set_command([0.1, 0.0])
    rtf = []
    for _ in range(5):
        t = time.perf_counter()
        world.step(200 * CONTROL_DT)
        rtf.append(2.0 / (time.perf_counter() - t))
    results["driver_free_run_real_time_factor"] = _stats(rtf)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    for name, r in results.items():
        if "push_4s_cpu_s" in r:
            print(
                f"{name:<14} push 4 s: {1000 * r['push_4s_cpu_s']['median']:.1f} ms CPU   "
                f"cloud: {1000 * r['cloud_wall_s']['median']:.1f} ms"
            )
    free = results["driver_free_run_real_time_factor"]["median"]
    print(f"driver free-run real-time factor: {free:.0f}x")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
