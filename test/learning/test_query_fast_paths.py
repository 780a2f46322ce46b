"""The fast paths of the query densities give the plain computation's results.

- the footprint test, which tests only the (pose, point) pairs near the footprint's
  bounding box, against every point in every rectangle;
- each kernel's own ``Q^L`` (the ranking), from the kernels' own KD-tree, against
  :meth:`QueryDensity.log_q` at the kernels (the generic path): bitwise;
- a link's query density and prediction built lazily (only the requested link) or after
  both links' densities: the same prediction.
"""

import numpy as np
import pytest
from synthetic_shots import cuboid_shot

from pioneer_push_predictor.density import GaussianBlock, ProductKDE, QuaternionBlock
from pioneer_push_predictor.geometry import pose_to_se2
from pioneer_push_predictor.learning import (
    STRAIGHT,
    PushPredictor,
    QuerySettings,
    build_query_density,
    collides_with_object,
)
from pioneer_push_predictor.learning.query import _RECTS
from pioneer_push_predictor.robot import Link, base_pose_from_link


def _cuboid(seed=3):
    return cuboid_shot(seed)[0]


def _plain_collides(link_poses, link, points, tol):
    """Every ground point against every rectangle of the footprint (shrunk by ``tol``)."""
    bx, by, byaw = pose_to_se2(base_pose_from_link(link_poses, link)).T
    out = np.zeros(len(link_poses), dtype=bool)
    for i in range(len(link_poses)):
        c, s = np.cos(byaw[i]), np.sin(byaw[i])
        dx, dy = points[:, 0] - bx[i], points[:, 1] - by[i]
        px, py = c * dx + s * dy, -s * dx + c * dy
        for rx, ry, ryaw, hx, hy in _RECTS:
            rc, rs = np.cos(ryaw), np.sin(ryaw)
            ex, ey = px - rx, py - ry
            inside = (np.abs(rc * ex + rs * ey) < hx - tol) & (
                np.abs(-rs * ex + rc * ey) < hy - tol
            )
            out[i] |= bool(inside.any())
    return out


@pytest.mark.parametrize("link", [Link.FRONT, Link.SIDE])
@pytest.mark.parametrize("tol", [0.005, 0.0, -0.01, -0.04])
def test_footprint_test_is_every_point_in_every_rectangle(synthetic, link, tol):
    model = synthetic[0]
    features = _cuboid()
    qd = build_query_density(model.contact_models[link], features, rng=0)
    rng = np.random.default_rng(1)
    poses = qd.link_poses[rng.integers(len(qd.link_poses), size=400)].copy()
    poses[:, :2] += rng.normal(size=(400, 2)) * 0.03  # some touching, some overlapping
    points = features.points[:, :2]
    settings = QuerySettings(collision_tolerance=tol, max_collision_points=len(points))
    got = collides_with_object(poses, link, features.points, settings)
    want = _plain_collides(poses, link, points, tol)
    assert 0 < want.sum() < len(want)  # both kinds of pose are tested
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("link", [Link.FRONT, Link.SIDE])
def test_kernel_ranking_is_log_q_at_the_kernels(synthetic, link):
    qd = build_query_density(synthetic[0].contact_models[link], _cuboid(), rng=0)
    assert len(qd.link_poses) > 256  # the KD-tree path
    np.testing.assert_array_equal(qd.kernel_log_q, qd.log_q(qd.link_poses))


@pytest.mark.parametrize("k", [40, 600])  # the dense and the KD-tree path
def test_log_density_at_kernels_is_log_density_of_the_centres(k):
    rng = np.random.default_rng(k)
    x, q, r = rng.normal(size=(k, 3)) * 0.02, rng.normal(size=(k, 4)), rng.normal(size=(k, 2))
    kde = ProductKDE((GaussianBlock(x, 0.005), QuaternionBlock(q, 50.0), GaussianBlock(r, 0.3)),
                     rng.normal(size=k))  # fmt: skip
    got, want = kde.log_density_at_kernels(), kde.log_density(x, q, r)
    if k > 256:
        np.testing.assert_array_equal(got, want)
    else:  # the dense path normalises the quaternions once more
        np.testing.assert_allclose(got, want, rtol=1e-12)


@pytest.mark.parametrize("link", [Link.FRONT, Link.SIDE])
def test_a_link_built_alone_predicts_as_after_both_links(synthetic, link):
    model, _, features, _ = synthetic
    lazy, eager = PushPredictor(model), PushPredictor(model)
    for lk in (Link.FRONT, Link.SIDE):
        eager.query_poses(features, lk, 20)
    kwargs = {"link": link, "num_env_contacts": 2, "num_predictions": 5}
    got = lazy.predict(features, STRAIGHT, rng=np.random.default_rng(4), **kwargs)
    want = eager.predict(features, STRAIGHT, rng=np.random.default_rng(4), **kwargs)
    np.testing.assert_array_equal(got.link_pose, want.link_pose)
    np.testing.assert_array_equal(got.object_poses, want.object_poses)
    np.testing.assert_array_equal(got.log_likelihoods, want.log_likelihoods)
    other = Link.SIDE if link is Link.FRONT else Link.FRONT
    assert other in eager._shot.of(features) and other not in lazy._shot.of(features)


def _plain_anneal(score, distances, extent, iterations, gen):
    """The contact frame's annealing one temperature at a time, on numpy scalars."""
    n = len(score)
    if n == 1:
        return 0
    state = int(gen.integers(n))
    best = state
    for t in np.linspace(1.0, 0.1, max(iterations, 1)):
        near = np.flatnonzero(distances[state] <= t * extent)
        proposal = int(near[gen.integers(len(near))])
        delta = score[proposal] - score[state]
        if delta >= 0.0 or gen.uniform() < np.exp(delta / (0.05 * t)):
            state = proposal
            if score[state] > score[best]:
                best = state
    return best


@pytest.mark.parametrize("seed", range(6))
def test_contact_frame_annealing_takes_the_plain_steps(seed):
    from pioneer_push_predictor.learning.query import _anneal_discrete

    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 80))
    positions = rng.normal(size=(n, 3)) * 0.05
    distances = np.linalg.norm(positions[None] - positions[:, None], axis=-1)
    score = rng.normal(size=n) * 0.3  # close scores: many uphill and downhill moves
    extent = float(np.max(np.ptp(positions, axis=0)))
    a, b = np.random.default_rng(seed + 100), np.random.default_rng(seed + 100)
    assert _anneal_discrete(score, distances, extent, 60, a) == _plain_anneal(
        score, distances, extent, 60, b
    )
    assert a.uniform() == b.uniform()  # the same draws were taken
