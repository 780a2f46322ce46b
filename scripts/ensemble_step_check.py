"""The physics ensemble's own simulation error, by time step: the true shape and each
push's exact nominal physics, so that neither the reconstruction nor the hidden-physics
prior adds anything.

For each shape (default: the training cube, the validation box and cylinder), the pushes
``experiments.shape_pushes`` makes (3 contacts per link, 2 shots, nominal world) are
rolled out once more by :class:`~pioneer_push_predictor.sim.ensemble.PushEnsemble` with
the object's own geometry, mass and the push's friction, at each ``--timesteps`` step;
prints the mean d_norm to the world's outcome (2 ms step, its own controller).

    PYTHONPATH=$PWD python scripts/ensemble_step_check.py
"""

from __future__ import annotations

import argparse

import numpy as np

SHAPES = (
    "training_cube",
    "pioneer_push_predictor/data/validation_objects/val_box.yaml",
    "pioneer_push_predictor/data/validation_objects/val_cylinder.yaml",
)


def main() -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import RunOptions
    from pioneer_push_predictor.experiments.shapes import shape_pushes
    from pioneer_push_predictor.geometry import quat_rotate
    from pioneer_push_predictor.learning import load_model
    from pioneer_push_predictor.metrics import pose_errors
    from pioneer_push_predictor.sim import load_object
    from pioneer_push_predictor.sim.ensemble import PushEnsemble
    from pioneer_push_predictor.sim.hidden import HiddenParams

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shapes", default=",".join(SHAPES), help="comma-separated objects")
    parser.add_argument("--timesteps", default="0.002,0.005,0.01,0.02", help="steps (s)")
    args = parser.parse_args()
    steps = [float(v) for v in args.timesteps.split(",")]
    model = load_model(shipped_model_path())
    for name in args.shapes.split(","):
        spec = load_object(name)
        shapes = shape_pushes(model, [name], 3, 0, RunOptions(workers=1), "nominal", 2)
        pushes = [p for sp in shapes for p in sp.pushes]
        cells = []
        for dt in steps:
            ensemble = PushEnsemble(spec, dt)
            errors = []
            for p in pushes:
                a = p.action
                push_dir = quat_rotate(p.link_pose[3:], np.array([1.0, 0.0, 0.0]))
                push_dir[2] = 0.0
                push_dir /= np.linalg.norm(push_dir)
                hidden = [HiddenParams.nominal(p.friction, spec.mass)]
                r = ensemble.run(p.robot_start, p.object_start, (a.linear_x, a.angular_z),
                                 a.duration, hidden, push_dir)  # fmt: skip
                errors.append(pose_errors(p.object_end, r.final_poses).d_norm[0])
            cells.append(f"{1000 * dt:g} ms {np.mean(errors):.4f}")
        print(f"{spec.name}: {len(pushes)} pushes, d_norm to the world's outcome: "
              + ", ".join(cells), flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
