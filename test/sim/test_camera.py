"""The ray-cast Kinect: layout, frame, points on a known box, NaN where nothing is hit."""

from __future__ import annotations

import numpy as np
import pytest

from pioneer_push_predictor.camera import CameraIntrinsics, DepthNoise
from pioneer_push_predictor.geometry import inverse, make_pose, transform_points
from pioneer_push_predictor.sim import World, view_distance, viewing_pose

#: Points within this many noise sigmas of a face count as on it.
SIGMAS = 5.0


@pytest.fixture(scope="module")
def scene():
    world = World.from_object("training_cube")
    obj = make_pose([2.0, 1.0, 0.0])
    world.place(viewing_pose(obj, heading=0.3), obj, 0.25)
    return world, world.object_pose()


def test_layout_and_range(scene):
    world, _ = scene
    cloud = world.depth_cloud(rng=0)
    intr = CameraIntrinsics()
    assert cloud.shape == (intr.height, intr.width, 3) and cloud.dtype == np.float32
    z = cloud[..., 2]
    valid = np.isfinite(z)
    assert valid.any()
    assert np.all(np.isnan(cloud[~valid]))
    assert z[valid].min() >= intr.min_range and z[valid].max() <= intr.max_range
    # optical frame: the pixel's direction times depth
    v, u = np.nonzero(valid)
    np.testing.assert_allclose(cloud[v, u, 0], (u - intr.cx) / intr.fx * z[v, u], rtol=1e-5)


def test_box_points_lie_on_its_faces_within_the_noise(scene):
    world, obj = scene
    cloud = world.depth_cloud(rng=1).reshape(-1, 3).astype(np.float64)
    cloud = cloud[np.isfinite(cloud[:, 2])]
    odom = transform_points(world.camera_pose(), cloud)
    on_object = odom[odom[:, 2] > 0.03]  # above the ground (beyond its noise)
    assert len(on_object) > 500
    local = transform_points(inverse(obj), on_object)
    # distance to the box surface: for points near the box, max |coord| minus half size
    depth = np.linalg.norm(on_object - world.camera_pose()[:3], axis=1)
    sigma = DepthNoise().sigma(depth)
    dist = np.abs(np.max(np.abs(local) - 0.1, axis=1))
    assert np.mean(dist < SIGMAS * sigma + 1e-4) > 0.99


def test_ground_points_are_on_the_ground_and_noise_off_is_exact(scene):
    world, obj = scene
    saved = world.noise
    world.noise = DepthNoise(scale=0.0)
    try:
        cloud = world.depth_cloud(rng=0).reshape(-1, 3).astype(np.float64)
    finally:
        world.noise = saved
    cloud = cloud[np.isfinite(cloud[:, 2])]
    odom = transform_points(world.camera_pose(), cloud)
    away = np.linalg.norm(odom[:, :2] - obj[:2], axis=1) > 0.15  # outside the cube
    assert away.sum() > 100_000
    assert np.abs(odom[away, 2]).max() < 1e-4


def test_nan_where_nothing_is_hit():
    world = World.from_object("training_cube")
    # camera looking up at the sky: pitch -30° → every ray misses
    from pioneer_push_predictor.camera import CameraMount

    up = World(world.spec, mount=CameraMount(xyz_rpy=(0.0, 0.0, 0.85, 0.0, -0.6, 0.0)))
    up.place(make_pose([0, 0, 0]), make_pose([5.0, 5.0, 0.0]), 0.2)
    assert np.isnan(up.depth_cloud(rng=0)).all()


def test_view_distance_puts_the_object_in_view():
    assert 0.5 < view_distance() < 2.0
    world = World.from_object("cylinder")
    obj = make_pose([0.5, -1.0, 0.0])
    world.place(viewing_pose(obj, heading=-1.0), obj, 0.2)
    assert world.camera_sees_object()
