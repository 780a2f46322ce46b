"""Milliseconds per reconstruction (the physics predictor's shape from one shot), on one core.

Shots of the validation shapes (the training cube and cylinder, the package's and the
examples' validation shapes) in the nominal and perturbed worlds, two per shape and world,
each reconstructed from all its features and with its top 30 % cut off (a taller object,
a lower camera: the completions); CPU seconds (``time.process_time``). Writes JSON.

    PYTHONPATH=$PWD python bench/bench_reconstruction.py --out bench/results/reconstruction.json
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from pioneer_push_predictor.experiments import object_pose_on_ground, validation_objects  # noqa: E402
from pioneer_push_predictor.experiments.shapes import SHAPE_HEADING, SHAPE_POSE  # noqa: E402
from pioneer_push_predictor.experiments.shot import take_shot  # noqa: E402
from pioneer_push_predictor.geometry import quat_to_matrix  # noqa: E402
from pioneer_push_predictor.reconstruction import ReconstructionError, reconstruct  # noqa: E402
from pioneer_push_predictor.sim import World, load_object  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def _shots(seed: int) -> list[tuple[str, np.ndarray, np.ndarray]]:
    names = (
        "training_cube",
        "training_cylinder",
        *(str(p) for p in validation_objects()),
        *sorted(str(p) for p in (ROOT / "examples/validation_objects").glob("*.yaml")),
    )
    out = []
    for i, name in enumerate(names):
        for w, world_name in enumerate(("nominal", "perturbed")):
            world = World(load_object(name), world=world_name)
            gen = np.random.default_rng([seed, w, i])
            x, y, yaw = SHAPE_POSE
            for k in range(2):
                pose = object_pose_on_ground(world, x, y, yaw + np.pi * k / 2)
                f = take_shot(world, pose, SHAPE_HEADING, gen).features
                normals = quat_to_matrix(f.poses[:, 3:])[:, :, 2]
                out.append((f"{world_name}/{Path(name).stem}", f.positions, normals))
                low = f.positions[:, 2] < 0.7 * f.positions[:, 2].max()
                out.append((f"{world_name}/{Path(name).stem}/cut", f.positions[low], normals[low]))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3, help="timed passes over the shots")
    parser.add_argument("--out", type=Path, default=Path("bench/results/reconstruction.json"))
    args = parser.parse_args()
    shots = _shots(args.seed)
    for _, pos, nrm in shots[:2]:  # warm-up: imports, first calls
        reconstruct(pos, nrm)
    per_shot: dict[str, list[float]] = {name: [] for name, _, _ in shots}
    refused = 0
    for _ in range(args.repeats):
        for name, pos, nrm in shots:
            t = time.process_time()
            try:
                reconstruct(pos, nrm)
            except ReconstructionError:
                refused += 1
            per_shot[name].append(time.process_time() - t)
    best = np.array([min(v) for v in per_shot.values()])
    result = {
        "machine": {
            "processor": platform.machine(),
            "python": platform.python_version(),
            "load_average": list(os.getloadavg()),
        },
        "shots": len(shots),
        "refused": refused // args.repeats,
        "ms_per_reconstruction": {
            "mean": float(1e3 * best.mean()),
            "median": float(1e3 * np.median(best)),
            "p90": float(1e3 * np.percentile(best, 90)),
        },
        "command": "PYTHONPATH=$PWD python bench/bench_reconstruction.py "
        f"--seed {args.seed} --repeats {args.repeats}",
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(json.dumps(result["ms_per_reconstruction"]), f"over {len(shots)} shots")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
