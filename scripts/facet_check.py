"""What a polygon's facets do to a push: the same pushes simulated with an object's own
MuJoCo geometry and with its outline as a prism mesh (a cylinder as a 32-gon).

For each shape (default: the validation box and cylinder and the training cube), the
pushes ``experiments.shape_pushes`` makes (3 contacts per link, 2 shots, nominal world)
are simulated again in a world of the prism version, with each push's friction; the mean
d_norm between the two final poses is printed (0 for the object itself: the world is
deterministic).

    PYTHONPATH=$PWD python scripts/facet_check.py
"""

from __future__ import annotations

import argparse

import numpy as np

SHAPES = (
    "pioneer_push_predictor/data/validation_objects/val_box.yaml",
    "pioneer_push_predictor/data/validation_objects/val_cylinder.yaml",
    "training_cube",
)


def main() -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import RunOptions
    from pioneer_push_predictor.experiments.shapes import shape_pushes
    from pioneer_push_predictor.learning import load_model
    from pioneer_push_predictor.metrics import pose_errors
    from pioneer_push_predictor.sim import World, load_object, parse_object

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shapes", default=",".join(SHAPES), help="comma-separated objects")
    args = parser.parse_args()
    model = load_model(shipped_model_path())
    for name in args.shapes.split(","):
        spec = load_object(name)
        text = (
            f"type: prism\npolygon: {spec.outline().tolist()}\nheight: {spec.height}\n"
            f"mass: {spec.mass}\n"
        )
        own, prism = World(spec), World(parse_object(text, name="prism"))
        same: list[float] = []
        faceted: list[float] = []
        for sp in shape_pushes(model, [name], 3, 0, RunOptions(workers=1), "nominal", 2):
            for p in sp.pushes:
                twist = (p.action.linear_x, p.action.angular_z)
                for world, out in ((own, same), (prism, faceted)):
                    r = world.push(p.robot_start, p.object_start, twist, p.action.duration,
                                   friction=p.friction)  # fmt: skip
                    out.append(pose_errors(p.object_end, r.object_poses[-1:]).d_norm[0])
        print(f"{spec.name}: {len(same)} pushes, d_norm to the truth: own geometry "
              f"{np.mean(same):.4f}, as a prism {np.mean(faceted):.4f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
