"""The cost of a round reconstruction: one physics prediction on a cylinder shot with the
footprint simulated as MuJoCo's cylinder primitive (shipped) and as the 32-gon prism it
was before, taking turns on the same queries (the machine's speed drifts).

A shot of the training cylinder in the nominal world, the front link in full contact with
the face the camera sees, the straight and the turning push, ``--repeats`` rounds; CPU
seconds (``time.process_time``) per prediction, the first round dropped (compilation).
Writes JSON.

    PYTHONPATH=$PWD python bench/bench_physics_round.py
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from pioneer_push_predictor import robot  # noqa: E402
from pioneer_push_predictor.experiments import full_contact_link_pose, object_pose_on_ground  # noqa: E402
from pioneer_push_predictor.experiments.shot import take_shot  # noqa: E402
from pioneer_push_predictor.learning import STRAIGHT, TURN_LEFT  # noqa: E402
from pioneer_push_predictor.predictors import PushQuery  # noqa: E402
from pioneer_push_predictor.predictors.physics import PhysicsPredictor, PhysicsSettings  # noqa: E402
from pioneer_push_predictor.reconstruction import ReconstructionSettings  # noqa: E402
from pioneer_push_predictor.sim import World, load_object  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "physics_round.json"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=8)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    world = World(load_object("training_cylinder"))
    pose = object_pose_on_ground(world, 1.0, 0.0, 0.3)
    shot = take_shot(world, pose, 0.0, np.random.default_rng(0))
    never_round = replace(ReconstructionSettings(), round_residual=0.0)
    variants = {
        "cylinder": PhysicsPredictor(PhysicsSettings()),
        "32-gon": PhysicsPredictor(PhysicsSettings(reconstruction=never_round)),
    }
    link_pose = full_contact_link_pose(world, shot, robot.Link.FRONT)
    times: dict[str, list[float]] = {k: [] for k in variants}
    for rep in range(args.repeats):
        for action in (STRAIGHT, TURN_LEFT):
            for name, predictor in variants.items():
                query = PushQuery(shot.features, robot.Link.FRONT, link_pose, action)
                t0 = time.process_time()
                predictor.predict(query, np.random.default_rng(rep))
                if rep > 0:
                    times[name].append(time.process_time() - t0)
    rows = {
        k: {"cpu_s_median": float(np.median(v)), "cpu_s_p90": float(np.percentile(v, 90)),
            "n": len(v)}
        for k, v in times.items()
    }  # fmt: skip
    result = {"load_average": list(os.getloadavg()), "rows": rows}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
