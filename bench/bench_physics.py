"""Seconds per prediction of the physics and hybrid predictors, on one core, by stage.

Shots of validation shapes (the training cube and cylinder, a tall box) in the nominal and
perturbed worlds; pushes from full-contact link poses on the face the camera sees; every
prediction timed in CPU seconds (``time.process_time``: this process only, so other jobs on
a shared machine inflate it less than wall time) and in wall seconds, with the stages of
the physics predictor (reconstruction, ensemble rollouts) and the ensemble size and time
step it ran with. ``--threads N`` runs each prediction's rollouts on N threads (the same
predictions; CPU seconds then add up the threads, wall seconds show what a free core
buys). Writes JSON.

    PYTHONPATH=$PWD python bench/bench_physics.py --out bench/results/physics.json
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from pioneer_push_predictor import robot  # noqa: E402
from pioneer_push_predictor.experiments import full_contact_link_pose, object_pose_on_ground  # noqa: E402
from pioneer_push_predictor.experiments.shot import take_shot  # noqa: E402
from pioneer_push_predictor.learning import STRAIGHT, TURN_LEFT, load_model  # noqa: E402
from pioneer_push_predictor.predictors import PredictorResources, PushQuery, build_predictor  # noqa: E402
from pioneer_push_predictor.predictors.physics import PhysicsPredictor, PhysicsSettings  # noqa: E402
from pioneer_push_predictor.sim import World, load_object  # noqa: E402

SHAPES = ("training_cube", "training_cylinder", "examples/validation_objects/val_tall_box.yaml")


def _stats(values: list[float]) -> dict:
    a = np.asarray(values)
    return {"median": float(np.median(a)), "p90": float(np.percentile(a, 90)), "n": len(a)}


def _queries(world_kind: str, seed: int) -> list[PushQuery]:
    out = []
    for i, name in enumerate(SHAPES):
        world = World(load_object(name), world=world_kind)
        pose = object_pose_on_ground(world, 1.1, 0.2, 0.2 + 0.4 * i)
        shot = take_shot(world, pose, 0.15, np.random.default_rng([seed, i]))
        for link in (robot.Link.FRONT, robot.Link.SIDE):
            link_pose = full_contact_link_pose(world, shot, link)
            for action in (STRAIGHT, TURN_LEFT):
                out.append(
                    PushQuery(shot.features, link, link_pose, action, camera_pose=shot.camera_pose)
                )
    return out


def _predictor(
    name: str, resources: PredictorResources, timestep: float | None, members: int | None
):
    """The registry's ``name`` predictor, or with rollouts of ``timestep`` s and an ensemble
    of ``members``."""
    if timestep is None and members is None:
        return build_predictor(name, resources)
    from pioneer_push_predictor.predictors.hybrid import HybridPredictor, HybridSettings

    physics = PhysicsSettings(threads=resources.sim_threads)
    if timestep is not None:
        physics = replace(physics, timestep=timestep)
    if members is not None:
        physics = replace(physics, members=members)
    if name == "physics":
        return PhysicsPredictor(physics)
    assert resources.model is not None
    return HybridPredictor(resources.model, resources, HybridSettings(physics=physics))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", help="model file for the hybrid (default: shipped)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("bench/results/physics.json"))
    parser.add_argument(
        "--timestep", type=float, help="physics step of the rollouts (s; default: the predictor's)"
    )
    parser.add_argument("--members", type=int, help="ensemble size (default: the predictor's)")
    parser.add_argument(
        "--threads", type=int, default=1, help="threads of the rollouts (default 1: one core)"
    )
    args = parser.parse_args()
    from pioneer_push_predictor.config import shipped_model_path

    model = load_model(args.model or shipped_model_path())
    resources = PredictorResources(model=model, sim_threads=args.threads)
    results: dict = {
        "machine": {
            "processor": platform.processor() or platform.machine(),
            "python": platform.python_version(),
            "load_average": list(os.getloadavg()),
        },
        "settings": {
            "members": args.members or PhysicsSettings().members,
            "timestep": args.timestep or PhysicsSettings().timestep,
            "threads": args.threads,
        },
        "rows": {},
    }
    # The machine's speed against a fixed yardstick: one 4 s push of the cube in the world
    # (2 ms step), CPU seconds; on an idle core of the reference machine this was 35 ms.
    world = World(load_object("training_cube"))
    queries = _queries("nominal", args.seed)
    ref = []
    for _ in range(5):
        c0 = time.process_time()
        start = queries[0].robot_pose
        assert start is not None  # set in PushQuery.__post_init__
        world.push(start, world.object_pose(), (0.1, 0.0), 4.0, friction=0.25)
        ref.append(time.process_time() - c0)
    results["reference_world_push_cpu_s"] = _stats(ref)
    for world_kind in ("nominal", "perturbed"):
        queries = _queries(world_kind, args.seed)
        for name in ("physics", "hybrid"):
            predictor = _predictor(name, resources, args.timestep, args.members)
            cpu, wall, recon, sim = [], [], [], []
            for k, query in enumerate(queries):
                rng = np.random.default_rng([args.seed, k])
                c0, w0 = time.process_time(), time.perf_counter()
                predictor.predict(query, rng)
                cpu.append(time.process_time() - c0)
                wall.append(time.perf_counter() - w0)
                if name == "physics" and isinstance(predictor, PhysicsPredictor):
                    fresh = PhysicsPredictor(predictor.settings)
                    c0 = time.process_time()
                    fresh.reconstruct(query)
                    recon.append(time.process_time() - c0)
                    c0 = time.process_time()
                    predictor.simulate(query, np.random.default_rng(k))
                    sim.append(time.process_time() - c0)
            row = {"cpu_s": _stats(cpu), "wall_s": _stats(wall)}
            if recon:
                row |= {"reconstruct_cpu_s": _stats(recon), "simulate_cpu_s": _stats(sim)}
            results["rows"][f"{world_kind}/{name}"] = row
            print(world_kind, name, json.dumps(row))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
