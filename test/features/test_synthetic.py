"""The synthetic Kinect: exact ground depth, range limits, noise level, shape distances."""

from __future__ import annotations

import numpy as np
import pytest

from pioneer_push_predictor.camera import DepthNoise
from pioneer_push_predictor.features.synthetic import (
    Box,
    Cylinder,
    Scene,
    Sphere,
    SyntheticKinect,
    surface_distance,
)
from pioneer_push_predictor.geometry import transform_points

QUIET = SyntheticKinect(noise=DepthNoise(scale=0.0))


def test_noise_free_ground_points_lie_on_the_ground():
    cloud = QUIET.render(Scene(()), rng=0)
    assert cloud.shape == (480, 640, 3) and cloud.dtype == np.float32
    valid = np.isfinite(cloud[..., 2])
    assert valid.mean() > 0.5
    world = transform_points(QUIET.camera_pose(), cloud[valid].astype(np.float64))
    np.testing.assert_allclose(world[:, 2], 0.0, atol=2e-5)
    z = cloud[valid][:, 2]
    assert z.min() >= 0.5 and z.max() <= 4.5  # range limits; beyond is NaN


def test_no_ground_no_shapes_is_all_nan():
    assert np.isnan(QUIET.render(Scene((), ground=False), rng=0)).all()


@pytest.mark.parametrize("shape", [Box(yaw=0.3), Cylinder(), Sphere()])
def test_noise_free_hits_are_on_the_shape(shape):
    cloud = QUIET.render(Scene((shape,), ground=False), rng=0)
    valid = np.isfinite(cloud[..., 2])
    assert valid.sum() > 1000
    world = transform_points(QUIET.camera_pose(), cloud[valid].astype(np.float64))
    assert np.max(surface_distance(shape, world)) < 1e-4


def test_noise_matches_the_camera_model():
    noisy = SyntheticKinect().render(Scene(()), rng=1)
    clean = QUIET.render(Scene(()), rng=1)
    both = np.isfinite(noisy[..., 2]) & np.isfinite(clean[..., 2])
    z = clean[..., 2][both]
    near = (z > 1.0) & (z < 1.2)
    residual = (noisy[..., 2][both] - z)[near]
    expected = DepthNoise().sigma(1.1)
    assert 0.9 * expected < residual.std() < 1.1 * expected
    assert abs(residual.mean()) < 0.1 * expected
