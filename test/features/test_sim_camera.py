"""Features from the MuJoCo world's simulated Kinect (not the synthetic renderer).

The same accuracy checks as on synthetic clouds, on the camera the whole system uses.
"""

from __future__ import annotations

import numpy as np
import pytest

from pioneer_push_predictor.features import extract_features
from pioneer_push_predictor.features.synthetic import Box, Cylinder, surface_distance
from pioneer_push_predictor.geometry import make_pose, quat_from_yaw, quat_rotate, yaw_from_quat
from pioneer_push_predictor.sim import World
from pioneer_push_predictor.sim.placement import viewing_pose

MAX_MEDIAN_SURFACE_DISTANCE = 0.004  # m
MAX_MEDIAN_NORMAL_ERROR_DEG = 8.0


def _shot(name: str, yaw: float, seed: int):
    world = World.from_object(name)
    object_pose = make_pose([1.2, 0.3, 0.0], quat_from_yaw(yaw))
    robot_pose = viewing_pose(object_pose, heading=0.2)
    world.place(robot_pose, object_pose, friction=0.25)
    cloud = world.depth_cloud(rng=seed)
    features = extract_features(cloud, world.camera_pose(), rng=seed)
    return world, features


@pytest.mark.parametrize(("name", "yaw"), [("test_cube", 0.4), ("cylinder", 0.0)])
def test_features_lie_on_the_true_surface(name, yaw):
    world, features = _shot(name, yaw, seed=3)
    pose = world.object_pose()
    spec = world.spec
    xy = (float(pose[0]), float(pose[1]))
    if spec.type.value == "box":
        shape = Box(tuple(spec.size), xy, float(yaw_from_quat(pose[3:])))
    else:
        shape = Cylinder(spec.radius, spec.height, xy)
    assert len(features) >= 100
    d = surface_distance(shape, features.positions)
    assert np.median(d) < MAX_MEDIAN_SURFACE_DISTANCE
    normals = quat_rotate(features.poses[:, 3:], np.array([0.0, 0.0, 1.0]))
    # Normals point towards the camera: positive dot with the ray back to it.
    to_camera = world.camera_pose()[:3] - features.positions
    assert np.mean(np.sum(normals * to_camera, axis=1) > 0) > 0.95
    # The object pose's centroid is inside the object's footprint.
    assert np.linalg.norm(features.object_pose[:2] - pose[:2]) < 0.1


def test_cylinder_is_more_curved_than_cube():
    _, cube = _shot("test_cube", 0.4, seed=5)
    _, cylinder = _shot("cylinder", 0.0, seed=5)
    assert np.median(cylinder.curvatures[:, 0]) > 5.0 * np.median(cube.curvatures[:, 0])


def test_cylinder_normals_are_radial():
    world, features = _shot("cylinder", 0.0, seed=7)
    axis_xy = world.object_pose()[:2]
    normals = quat_rotate(features.poses[:, 3:], np.array([0.0, 0.0, 1.0]))
    side = np.abs(normals[:, 2]) < 0.3  # not the top face
    radial = features.positions[side, :2] - axis_xy
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    cos = np.sum(normals[side, :2] * radial, axis=1) / np.linalg.norm(normals[side, :2], axis=1)
    errors = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    assert np.median(errors) < MAX_MEDIAN_NORMAL_ERROR_DEG
