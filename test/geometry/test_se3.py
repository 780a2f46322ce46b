"""SE(3) core: algebraic properties (hypothesis) and cross-checks against scipy."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from pioneer_push_predictor import geometry as g

ATOL = 1e-9
seeds = st.integers(min_value=0, max_value=2**32 - 1)


def _same_rotation(q1, q2, atol=ATOL):
    return np.allclose(np.abs(np.sum(q1 * q2, axis=-1)), 1.0, atol=atol)


def _same_pose(a, b, atol=ATOL):
    return np.allclose(a[..., :3], b[..., :3], atol=atol) and _same_rotation(
        a[..., 3:], b[..., 3:], atol
    )


@settings(max_examples=50, deadline=None)
@given(seeds)
def test_compose_with_inverse_is_identity(seed):
    p = g.random_poses(seed, (16,))
    eye = np.broadcast_to(g.IDENTITY_POSE, p.shape)
    assert _same_pose(g.compose(p, g.inverse(p)), eye)
    assert _same_pose(g.compose(g.inverse(p), p), eye)


@settings(max_examples=50, deadline=None)
@given(seeds)
def test_compose_is_associative(seed):
    a, b, c = g.random_poses(seed, (3, 8))
    assert _same_pose(g.compose(g.compose(a, b), c), g.compose(a, g.compose(b, c)))


@settings(max_examples=50, deadline=None)
@given(seeds)
def test_matrix_round_trips(seed):
    p = g.random_poses(seed, (8,))
    assert _same_pose(g.matrix_to_pose(g.pose_to_matrix(p)), p)
    q = p[:, 3:]
    assert _same_rotation(g.matrix_to_quat(g.quat_to_matrix(q)), q)
    assert np.all(g.matrix_to_quat(g.quat_to_matrix(q))[:, 3] >= 0.0)


@settings(max_examples=30, deadline=None)
@given(seeds)
def test_matches_scipy(seed):
    rng = np.random.default_rng(seed)
    q = g.random_quats(rng, (10,))
    v = rng.normal(size=(10, 3))
    r = Rotation.from_quat(q)  # scipy is scalar-last too
    np.testing.assert_allclose(g.quat_to_matrix(q), r.as_matrix(), atol=ATOL)
    np.testing.assert_allclose(g.quat_rotate(q, v), r.apply(v), atol=ATOL)
    q2 = g.random_quats(rng, (10,))
    prod = g.quat_multiply(q, q2)
    assert _same_rotation(prod, (r * Rotation.from_quat(q2)).as_quat())
    np.testing.assert_allclose(
        g.quat_to_rotvec(q), Rotation.from_quat(g.quat_canonical(q)).as_rotvec(), atol=1e-7
    )
    rotvec = rng.normal(size=(10, 3))
    assert _same_rotation(g.quat_from_rotvec(rotvec), Rotation.from_rotvec(rotvec).as_quat())
    m = r.as_matrix()
    assert _same_rotation(g.matrix_to_quat(m), q)


def test_matrix_to_quat_every_pivot_branch():
    # Rotations by π about each axis and the identity hit the four pivot cases.
    for rotvec in ([0, 0, 0], [np.pi, 0, 0], [0, np.pi, 0], [0, 0, np.pi], [2.0, 1.0, -0.5]):
        r = Rotation.from_rotvec(rotvec)
        assert _same_rotation(g.matrix_to_quat(r.as_matrix()), r.as_quat())


@settings(max_examples=30, deadline=None)
@given(seeds)
def test_batched_equals_unbatched(seed):
    a = g.random_poses(seed, (4, 5))
    b = g.random_poses(seed + 1, (4, 5))
    pts = np.random.default_rng(seed).normal(size=(4, 5, 3))
    batched = g.compose(a, b)
    batched_pts = g.transform_points(a, pts)
    for i in range(4):
        for j in range(5):
            np.testing.assert_allclose(batched[i, j], g.compose(a[i, j], b[i, j]))
            np.testing.assert_allclose(batched_pts[i, j], g.transform_points(a[i, j], pts[i, j]))


def test_broadcasting_one_pose_over_many():
    a = g.random_poses(1)
    b = g.random_poses(2, (6,))
    out = g.compose(a, b)
    assert out.shape == (6, 7)
    np.testing.assert_allclose(out[3], g.compose(a, b[3]))


def test_transform_points_matches_matrix():
    p = g.random_poses(3, (5,))
    pts = np.random.default_rng(3).normal(size=(5, 3))
    m = g.pose_to_matrix(p)
    expected = np.einsum("nij,nj->ni", m[:, :3, :3], pts) + m[:, :3, 3]
    np.testing.assert_allclose(g.transform_points(p, pts), expected, atol=ATOL)


def test_relative_is_inverse_compose():
    a, b = g.random_poses(4, (2, 3))
    np.testing.assert_allclose(g.compose(a, g.relative(a, b)), b, atol=ATOL)


def test_quat_distance_properties():
    q = g.random_quats(5, (20,))
    np.testing.assert_allclose(g.quat_distance(q, q), 0.0, atol=ATOL)
    np.testing.assert_allclose(g.quat_distance(q, -q), 0.0, atol=ATOL)
    # A rotation by θ: 1 − cos²(θ/2) = sin²(θ/2).
    theta = 0.7
    r = g.quat_from_yaw(theta)
    np.testing.assert_allclose(g.quat_distance(g.IDENTITY_QUAT, r), np.sin(theta / 2) ** 2)
    np.testing.assert_allclose(g.quat_angle(g.IDENTITY_QUAT, r), theta)


def test_se2_round_trip_and_yaw():
    se2 = np.array([[1.0, -2.0, 0.3], [0.0, 0.5, -3.0]])
    pose = g.pose_from_se2(se2, z=0.1)
    np.testing.assert_allclose(pose[:, 2], 0.1)
    np.testing.assert_allclose(g.pose_to_se2(pose), se2, atol=ATOL)
    np.testing.assert_allclose(
        g.wrap_angle([np.pi, -np.pi, 3 * np.pi + 0.1]), [-np.pi, -np.pi, -np.pi + 0.1]
    )


def test_wxyz_conversion_round_trip():
    q = g.random_quats(6, (3,))
    np.testing.assert_allclose(g.quat_from_wxyz(g.quat_to_wxyz(q)), q)
    np.testing.assert_allclose(g.quat_to_wxyz(g.IDENTITY_QUAT), [1, 0, 0, 0])


def test_random_is_seeded_and_uniformish():
    np.testing.assert_array_equal(g.random_poses(7, (3,)), g.random_poses(7, (3,)))
    q = g.random_quats(8, (20000,))
    # Haar measure: the mean of q_w² is 1/4 for every component.
    np.testing.assert_allclose(np.mean(q**2, axis=0), 0.25, atol=0.01)


@pytest.mark.parametrize(
    ("func", "arg", "match"),
    [
        (g.quat_normalize, np.zeros(4), "zero or non-finite"),
        (g.quat_normalize, [np.nan, 0, 0, 1], "zero or non-finite"),
        (g.compose, np.zeros(6), r"shape \(\.\.\., 7\)"),
        (g.matrix_to_quat, np.eye(4), r"shape \(\.\.\., 3, 3\)"),
        (g.quat_rotate, np.zeros(3), r"shape \(\.\.\., 4\)"),
    ],
)
def test_bad_input_raises(func, arg, match):
    with pytest.raises(g.GeometryError, match=match):
        if func in (g.compose, g.quat_rotate):
            func(arg, arg)
        else:
            func(arg)


def test_as_generator_rejects_nonsense():
    from pioneer_push_predictor.rng import as_generator

    gen = np.random.default_rng(0)
    assert as_generator(gen) is gen
    with pytest.raises(TypeError, match="numpy Generator"):
        as_generator("seed")
