"""Seconds per prediction of the learned predictors — the improved RO, RO+3OE, RO+5OE and
the paper's — with the default and the paper budget.

Runs on one core (BLAS threads pinned to 1 before numpy loads) on the shipped model
(``--model synthetic``: a synthetic model, the carry rule of
``pioneer_push_predictor.learning.synthetic``; or any model file). Reports the median and
spread over ``--repeats`` predictions (wall time, and the process's CPU time, which is what
to read on a loaded machine), both with the query density cached (the service's
case: one shot, many requests) and built afresh, and the error against the synthetic
carry rule (meaningful only with the synthetic model), and writes JSON.

    PYTHONPATH=$PWD python bench/bench_predictor.py --out bench/results/predictor.json
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from pioneer_push_predictor.commands.evaluate import parse_actions  # noqa: E402
from pioneer_push_predictor.config import shipped_model_path  # noqa: E402
from pioneer_push_predictor.geometry import compose, make_pose, pose_distance, quat_from_yaw  # noqa: E402
from pioneer_push_predictor.learning import (  # noqa: E402
    DEFAULT_BUDGET,
    PAPER_BUDGET,
    TURN_LEFT,
    Action,
    PushPredictor,
    load_model,
    object_displacement,
)
from pioneer_push_predictor.learning.contact import ContactModel  # noqa: E402
from pioneer_push_predictor.learning.motion import MotionModel  # noqa: E402
from pioneer_push_predictor.learning.synthetic import (  # noqa: E402
    SYNTHETIC_CAMERA,
    box_shot,
    carry_push,
    synthetic_training_set,
)
from pioneer_push_predictor.predictors import (  # noqa: E402
    PredictorResources,
    PushQuery,
    build_predictor,
)
from pioneer_push_predictor.robot import Link  # noqa: E402

PREDICTORS = ("ro", "ro3oe", "ro5oe", "ro_paper", "ro3oe_paper", "ro5oe_paper")


def _stats(values: list[float]) -> dict:
    a = np.asarray(values)
    return {
        "median": float(np.median(a)),
        "p10": float(np.percentile(a, 10)),
        "p90": float(np.percentile(a, 90)),
        "min": float(a.min()),
        "n": len(a),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="", help="model file or 'synthetic' (default: shipped)")
    parser.add_argument("--repeats", type=int, default=10, help="predictions per default cell")
    parser.add_argument("--paper-repeats", type=int, default=2, help="… per paper-budget cell")
    parser.add_argument("--out", default="bench/results/predictor.json")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--budgets", default="default,paper", help="comma-separated")
    parser.add_argument("--predictors", default=",".join(PREDICTORS), help="comma-separated")
    parser.add_argument(
        "--action",
        default="",
        help="V:W_DEG:T (m/s, deg/s, s) instead of the trained left turn, e.g. 0.15:-15:2 "
        "(an untrained action needs a model with action-conditioned motion models)",
    )
    args = parser.parse_args()
    action = Action(*parse_actions(args.action)[0]) if args.action else TURN_LEFT
    command = "PYTHONPATH=$PWD python " + " ".join(sys.argv)
    load_start = os.getloadavg()[0]

    if args.model == "synthetic":
        model, _, _, _ = synthetic_training_set(contacts_per_link=30, repeats=3, seed=args.seed)
    else:
        model = load_model(args.model or shipped_model_path())
    size = np.array([0.2, 0.3, 0.3])
    pose = make_pose([1.1, 0.15, 0.15], quat_from_yaw(-0.3))
    features = box_shot(size, pose, SYNTHETIC_CAMERA, rng=args.seed)
    results = {}
    for budget_name, budget, repeats in (
        ("default", DEFAULT_BUDGET, args.repeats),
        ("paper", PAPER_BUDGET, args.paper_repeats),
    ):
        if budget_name not in args.budgets.split(","):
            continue
        for name in args.predictors.split(","):
            cached, fresh, errors, cpu = [], [], [], []
            resources = PredictorResources(model=model, budget=budget)
            predictor = build_predictor(name, resources)
            link_pose = PushPredictor(model).query_poses(features, "front", 1).link_poses[0]
            query = PushQuery(features, Link.FRONT, link_pose, action)
            predictor.predict(query, np.random.default_rng(0))
            for i in range(repeats):
                t0, c0 = time.perf_counter(), time.process_time()
                p = predictor.predict(query, np.random.default_rng(i + 1))
                cached.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
                truth = carry_push(p.link_pose, "front", pose, *action, friction=0.25)
                errors.append(float(pose_distance(compose(object_displacement(p)[0], pose),
                                                  truth)[0]))  # fmt: skip
            for i in range(max(1, repeats // 3)):
                t0 = time.perf_counter()
                build_predictor(name, resources).predict(query, np.random.default_rng(i + 1))
                fresh.append(time.perf_counter() - t0)
            results[f"{budget_name}/{name}"] = {
                "budget": budget.__dict__,
                "seconds_cached_query_density": _stats(cached),
                "seconds_with_query_density": _stats(fresh),
                "cpu_seconds_cached_query_density": _stats(cpu),
                "best_d_lin_m_mean": float(np.mean(errors)),
            }
            print(
                f"{budget_name:8s} {name:11s} {np.median(cached):7.3f} s (cached Q; CPU "
                f"{np.median(cpu):.3f} s)  "
                f"{np.median(fresh):7.3f} s (fresh Q)  d_lin {np.mean(errors) * 100:5.2f} cm",
                flush=True,
            )
    kernel_models: tuple[MotionModel | ContactModel, ...] = (
        *model.motion_models,
        *model.contact_models.values(),
        model.environment_model,
    )
    model_bytes = sum(a.nbytes for m in kernel_models for a in (m.u, m.r, m.weights))
    out = {
        "what": "seconds per prediction (wall; cpu_*: process CPU time, which a loaded machine "
        f"inflates less), one core, synthetic cuboid shot, action {tuple(action)}, front link",
        "command": command,
        "model": args.model or str(shipped_model_path()),
        "machine": {
            "python": platform.python_version(),
            "cpu": platform.processor(),
            "cores_visible": os.cpu_count(),
            "load_average_1min": [load_start, os.getloadavg()[0]],
        },
        "model_kernel_bytes": int(model_bytes),
        "results": results,
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
