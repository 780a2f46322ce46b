"""Screw motions: log/exp against scipy's matrix logarithm, powers, change of frame."""

import numpy as np
import pytest
from scipy.linalg import expm, logm

from pioneer_push_predictor.geometry import (
    IDENTITY_POSE,
    compose,
    inverse,
    make_pose,
    pose_exp,
    pose_log,
    pose_power,
    pose_to_matrix,
    quat_from_yaw,
    random_poses,
)


def _same_pose(a, b, atol=1e-9):
    a, b = np.asarray(a), np.asarray(b)
    np.testing.assert_allclose(a[..., :3], b[..., :3], atol=atol)
    dots = np.abs(np.sum(a[..., 3:] * b[..., 3:], axis=-1))
    np.testing.assert_allclose(dots, 1.0, atol=atol)


def test_log_agrees_with_the_matrix_logarithm():
    poses = random_poses(np.random.default_rng(0), (20,), 0.7)
    twists = pose_log(poses)
    for pose, twist in zip(poses, twists, strict=True):
        lg = logm(pose_to_matrix(pose)).real
        rho = lg[:3, 3]
        omega = np.array([lg[2, 1], lg[0, 2], lg[1, 0]])
        np.testing.assert_allclose(twist, np.concatenate([rho, omega]), atol=1e-8)


def test_exp_agrees_with_the_matrix_exponential_and_inverts_log():
    gen = np.random.default_rng(1)
    twists = np.concatenate([gen.normal(size=(10, 3)), gen.uniform(-1.5, 1.5, (10, 3))], axis=1)
    twists = np.concatenate([twists, [[0.3, -0.1, 0.0, 0.0, 0.0, 0.0],
                                      [0.1, 0.2, 0.0, 0.0, 0.0, 1e-7]]])  # fmt: skip
    poses = pose_exp(twists)
    for twist, pose in zip(twists, poses, strict=True):
        hat = np.zeros((4, 4))
        hat[:3, 3] = twist[:3]
        wx, wy, wz = twist[3:]
        hat[:3, :3] = [[0, -wz, wy], [wz, 0, -wx], [-wy, wx, 0]]
        np.testing.assert_allclose(pose_to_matrix(pose), expm(hat), atol=1e-9)
    _same_pose(pose_exp(pose_log(poses)), poses)


@pytest.mark.parametrize("yaw", [0.0, 1e-6, 0.3, -2.5])
def test_powers_are_screw_multiples(yaw):
    m = make_pose([0.2, -0.05, 0.01], quat_from_yaw(yaw))
    _same_pose(pose_power(m, 0.0), IDENTITY_POSE)
    _same_pose(pose_power(m, 1.0), m)
    _same_pose(pose_power(m, 2.0), compose(m, m))
    half = pose_power(m, 0.5)
    _same_pose(compose(half, half), m)
    _same_pose(pose_power(m, -1.0), inverse(m))


def test_raising_commutes_with_a_change_of_frame():
    gen = np.random.default_rng(2)
    m = make_pose([0.3, 0.1, 0.0], quat_from_yaw(0.4))
    frames = random_poses(gen, (5,), 0.5)
    s = gen.uniform(0.2, 3.0, 5)
    local = compose(compose(inverse(frames), m), frames)
    raised_local = pose_power(local, s)
    raised_world = pose_power(np.broadcast_to(m, (5, 7)), s)
    _same_pose(raised_local, compose(compose(inverse(frames), raised_world), frames))
