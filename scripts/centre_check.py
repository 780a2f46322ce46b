"""The object-centre estimate against the true centre of mass, on 8 shapes and 3 views.

    PYTHONPATH=$PWD python scripts/centre_check.py

Prints, per shape, the mean horizontal error of ``features/centre.py``'s centre (what the
improved learned predictors condition on) and of the visible points' centroid (the
origin of the object frame estimated from the shot).
"""

from __future__ import annotations

import numpy as np

from pioneer_push_predictor.experiments import object_pose_on_ground, take_shot
from pioneer_push_predictor.learning.context import object_centre
from pioneer_push_predictor.sim import World, load_object

NAMES = (
    "test_cube", "cuboid", "triangular_prism", "cylinder", "l_prism",
    "examples/objects/t_prism.yaml", "examples/objects/hexagonal_prism.yaml",
    "examples/objects/drum.yaml",
)  # fmt: skip
#: Object (x, y, yaw) and camera heading of each view.
VIEWS = ((1.1, 0.2, 0.2, 0.15), (1.3, -0.2, 1.0, -0.3), (0.9, 0.3, -0.7, 0.4))


def main() -> None:
    print(f"{'shape':40s} {'centre (cm)':>12s} {'point centroid (cm)':>20s}")
    for name in NAMES:
        world = World(load_object(name))
        centre_err, centroid_err = [], []
        for seed, (x, y, yaw, heading) in enumerate(VIEWS):
            shot = take_shot(world, object_pose_on_ground(world, x, y, yaw), heading, seed)
            com = world.data.xipos[world.model.body("object").id]
            centre_err.append(np.linalg.norm(object_centre(shot.features)[:2] - com[:2]))
            centroid_err.append(np.linalg.norm(shot.features.object_pose[:2] - com[:2]))
        print(f"{name:40s} {100 * np.mean(centre_err):12.1f} {100 * np.mean(centroid_err):20.1f}")


if __name__ == "__main__":
    main()
