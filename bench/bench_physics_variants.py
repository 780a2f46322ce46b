"""What the physics predictor's cost is made of, and what cheaper settings would cost in outcome.

On ``bench_physics.py``'s nominal-world queries: CPU seconds per ensemble (``simulate``)
with the shipped settings and with variants — other physics steps and ensemble sizes, a
tighter solver tolerance, fewer solver iterations — taking turns on each query, their
cost relative to the shipped settings', and how far each variant's mean ensemble outcome
moves from the shipped settings' (same hidden-physics draws per query), plus MuJoCo's own
timers of one member's push (µs per step, by stage).

    PYTHONPATH=$PWD python bench/bench_physics_variants.py
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_physics import _queries  # noqa: E402

from pioneer_push_predictor.predictors.physics import PhysicsPredictor, PhysicsSettings  # noqa: E402


def _predictor(settings: PhysicsSettings, solver: dict | None = None) -> PhysicsPredictor:
    predictor = PhysicsPredictor(settings)
    if solver:
        original = predictor._ensemble

        def patched(rec, scale, yaw):
            ensemble = original(rec, scale, yaw)
            for key, value in solver.items():
                setattr(ensemble.model.opt, key, value)
            return ensemble

        predictor._ensemble = patched  # type: ignore[method-assign]
    return predictor


def _run_all(variants: dict, queries) -> dict:
    """Per variant: ``(mean outcome per query (Q, 3), CPU seconds per query)``. The
    variants take turns on each query, so the machine's drifting speed (this virtual
    machine's varies by up to 2 × within minutes) hits them alike."""
    predictors = {name: _predictor(*v) for name, v in variants.items()}
    means: dict = {name: [] for name in variants}
    cpu: dict = {name: [] for name in variants}
    for k, query in enumerate(queries):
        for name, predictor in predictors.items():
            predictor.reconstruct(query)
            c0 = time.process_time()
            ens = predictor.simulate(query, np.random.default_rng(k))
            cpu[name].append(time.process_time() - c0)
            means[name].append(ens.planar.mean(axis=0))
    return {name: (np.array(means[name]), cpu[name]) for name in variants}


def _timers(query) -> dict:
    predictor = PhysicsPredictor()
    rec = predictor.reconstruct(query)
    ensemble = predictor._ensemble(rec, 1.0, 0.0)
    model = ensemble.model
    data = mujoco.MjData(model)
    steps = 800
    for _ in range(steps):
        mujoco.mj_step(model, data)
    out = {}
    for i in range(int(mujoco.mjtTimer.mjNTIMER)):
        timer = data.timer[i]
        if timer.number:
            name = mujoco.mjtTimer(i).name.removeprefix("mjTIMER_").lower()
            out[name] = round(timer.duration / timer.number * 1e6, 1)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("bench/results/physics_variants.json"))
    args = parser.parse_args()
    queries = _queries("nominal", args.seed)
    base = PhysicsSettings()
    variants = {
        "shipped (20 ms, 16 members)": (base, None),
        "20 ms, 12 members": (replace(base, members=12), None),
        "10 ms, 12 members (shipped before)": (replace(base, timestep=0.01, members=12), None),
        "10 ms, 16 members": (replace(base, timestep=0.01), None),
        "5 ms, 12 members": (replace(base, timestep=0.005, members=12), None),
        "solver tolerance 1e-6": (base, {"tolerance": 1e-6}),
        "at most 4 solver iterations": (base, {"iterations": 4}),
        "PGS solver": (base, {"solver": mujoco.mjtSolver.mjSOL_PGS}),
        "CG solver": (base, {"solver": mujoco.mjtSolver.mjSOL_CG}),
        "pyramidal friction cones": (base, {"cone": mujoco.mjtCone.mjCONE_PYRAMIDAL}),
    }
    results: dict = {"load_average": list(os.getloadavg()), "queries": len(queries), "rows": {}}
    runs = _run_all(variants, queries)
    ref = runs["shipped (20 ms, 16 members)"][0]
    ref_cpu = np.asarray(runs["shipped (20 ms, 16 members)"][1])
    for name, (means, cpu) in runs.items():
        d = means - ref
        move = np.linalg.norm(d[:, :2], axis=1)
        results["rows"][name] = {
            "cpu_s_mean": float(np.mean(cpu)),
            "cpu_s_median": float(np.median(cpu)),
            "cpu_vs_shipped_median": float(np.median(np.asarray(cpu) / ref_cpu)),
            "moved_cm_mean": float(100 * move.mean()),
            "moved_cm_max": float(100 * move.max()),
            "moved_deg_mean": float(np.degrees(np.abs(d[:, 2])).mean()),
        }
        print(name, json.dumps(results["rows"][name]))
    results["timers_us_per_step"] = _timers(queries[0])
    print("timers (µs per step, with the timers' own overhead)", results["timers_us_per_step"])
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
