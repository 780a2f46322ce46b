"""The object's centre from one shot (MuJoCo world, simulated Kinect) against the true
centre of mass, beside the visible points' centroid it replaces."""

from __future__ import annotations

import numpy as np
import pytest

from pioneer_push_predictor.experiments import object_pose_on_ground, take_shot
from pioneer_push_predictor.features import FeaturesError
from pioneer_push_predictor.features.centre import estimate_object_centre
from pioneer_push_predictor.learning.context import object_centre
from pioneer_push_predictor.sim import World, load_object

#: Object poses (x, y, yaw) and camera headings none of which the estimator was built on.
PLACEMENTS = ((1.1, 0.2, 0.2, 0.15), (1.3, -0.2, 1.0, -0.3))


@pytest.mark.parametrize(
    "name",
    ["test_cube", "triangular_prism", "cylinder", "l_prism", "examples/objects/t_prism.yaml"],
)
def test_centre_is_near_the_centre_of_mass(name):
    world = World(load_object(name))
    centre_err, centroid_err = [], []
    for i, (x, y, yaw, heading) in enumerate(PLACEMENTS):
        shot = take_shot(world, object_pose_on_ground(world, x, y, yaw), heading, i)
        com = world.data.xipos[world.model.body("object").id]
        centre = object_centre(shot.features)
        centre_err.append(np.linalg.norm(centre[:2] - com[:2]))
        centroid_err.append(np.linalg.norm(shot.features.object_pose[:2] - com[:2]))
    # Measured 1-3 mm; the visible points' centroid is 2-5 cm towards the camera.
    assert max(centre_err) < 0.008, centre_err
    assert np.mean(centre_err) < 0.5 * np.mean(centroid_err), (centre_err, centroid_err)


def test_hidden_top_falls_back_to_the_footprint():
    # Only a side wall: no top face within the band has enough points.
    rng = np.random.default_rng(0)
    wall = np.column_stack([rng.uniform(0.0, 0.2, 400), np.zeros(400), rng.uniform(0, 0.3, 400)])
    centre = estimate_object_centre(wall)
    assert centre[0] == pytest.approx(0.1, abs=0.02)
    assert centre[2] == pytest.approx(0.15, abs=0.01)


@pytest.mark.parametrize("points", [np.zeros((2, 3)), np.full((10, 3), np.nan)])
def test_too_few_or_non_finite_points_are_refused(points):
    with pytest.raises(FeaturesError, match="needs >= 3 finite points"):
        estimate_object_centre(points)
