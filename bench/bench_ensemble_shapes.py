"""Does the object's collision geometry set the cost of the physics predictor's rollouts?

Twelve rollouts (``PushEnsemble``, 10 ms step, hidden physics from the predictor's prior) of
one 4 s turning push of the 20 cm training cube as a box primitive, as a 4-gon and as a
12-gon prism (convex meshes, as reconstructions are), and of the training cylinder as a
cylinder primitive and as a 32-gon prism: CPU seconds (best of ``--rounds``) and the median
final x. Writes JSON.

    PYTHONPATH=$PWD python bench/bench_ensemble_shapes.py
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_report import machine, write_report

from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
from pioneer_push_predictor.sim import load_object
from pioneer_push_predictor.sim.ensemble import PushEnsemble
from pioneer_push_predictor.sim.hidden import PerturbationRanges
from pioneer_push_predictor.sim.objects import ObjectType


def _prism(spec, polygon):
    return dataclasses.replace(
        spec, type=ObjectType.PRISM, size=None, radius=None, polygon=tuple(polygon)
    )


def _gon(n: int, radius: float, phase: float) -> list[tuple[float, float]]:
    angles = np.linspace(0.0, 2.0 * np.pi, n + 1)[:-1] + phase
    return [(radius * np.cos(a), radius * np.sin(a)) for a in angles]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("bench/results/ensemble_shapes.json"))
    args = parser.parse_args()
    cube, cylinder = load_object("training_cube"), load_object("training_cylinder")
    if cube.size is None:
        raise ValueError("training_cube has no box size: it is meant to be a box")
    if cylinder.radius is None:
        raise ValueError("training_cylinder has no radius: it is meant to be a cylinder")
    half = 0.5 * cube.size[0]
    shapes = {
        "cube as a box": cube,
        "cube as a 4-gon prism": _prism(cube, _gon(4, half * np.sqrt(2.0), np.pi / 4)),
        "cube as a 12-gon prism": _prism(cube, _gon(12, half * np.sqrt(2.0), np.pi / 12)),
        "cylinder as a cylinder": cylinder,
        "cylinder as a 32-gon prism": _prism(cylinder, _gon(32, cylinder.radius, 0.0)),
    }
    rng = np.random.default_rng(0)
    hidden = [PerturbationRanges().sample(cube.height, rng) for _ in range(12)]
    robot = make_pose([0.0, 0.0, 0.0], quat_from_yaw(0.0))
    rows = {}
    for name, spec in shapes.items():
        ensemble = PushEnsemble(spec, 0.01)
        extent = float(np.max(spec.outline()[:, 0]))
        obj = make_pose([0.232 + extent, 0.0, spec.rest_height], quat_from_yaw(0.0))
        times = []
        for _ in range(args.rounds):
            c0 = time.process_time()
            result = ensemble.run(robot, obj, (0.1, 0.1), 4.0, hidden)
            times.append(time.process_time() - c0)
        rows[name] = {
            "cpu_s": min(times),
            "final_x_median": float(np.median(result.final_poses[:, 0])),
        }
        print(f"{name:28s} {min(times):.3f} s per 12 rollouts")
    report = {
        "command": "PYTHONPATH=$PWD python bench/bench_ensemble_shapes.py "
        + " ".join(sys.argv[1:]),
        "machine": machine(load_average_1min=os.getloadavg()[0]),
        "results": rows,
    }
    write_report(args.out, report, "bench_ensemble_shapes")


if __name__ == "__main__":
    main()
