"""Query densities on a new object: reachable, collision-free, best first, fallbacks."""

import dataclasses

import numpy as np
import pytest
from synthetic_shots import cuboid_shot

from pioneer_push_predictor.geometry import make_pose, quat_from_yaw, quat_to_matrix, relative
from pioneer_push_predictor.learning import (
    LearningError,
    QuerySettings,
    build_query_density,
    choose_contact_frame,
    collides_with_object,
    contact_frames,
    project_to_reachable,
    sample_environment_frames,
)
from pioneer_push_predictor.robot import LINK_Z_CENTRE, Link, distance_to_link_face


@pytest.mark.parametrize("link", [Link.FRONT, Link.SIDE])
def test_query_poses_are_reachable_touching_and_collision_free(synthetic, link):
    model = synthetic[0]
    features, _ = cuboid_shot()
    qd = build_query_density(model.contact_models[link], features, rng=0)
    qp = qd.best(20)
    assert len(qp) == 20 and np.all(np.diff(qp.log_q) <= 0)  # best first
    np.testing.assert_allclose(qp.link_poses[:, 2], LINK_Z_CENTRE)
    rot = quat_to_matrix(qp.link_poses[:, 3:])
    np.testing.assert_allclose(rot[:, :, 2], [[0, 0, 1]] * 20, atol=1e-9)  # upright
    assert not collides_with_object(qp.link_poses, link, features.points).any()
    for pose in qp.link_poses:  # the link face touches the object
        assert distance_to_link_face(features.positions, pose, link).min() < 0.01
    np.testing.assert_allclose(
        relative(qp.base_poses, qp.link_poses)[:, :3],
        np.broadcast_to(relative(qp.base_poses[0], qp.link_poses[0])[:3], (20, 3)),
        atol=1e-9,
    )


def test_projection_rejects_tilted_and_far_poses():
    upright = make_pose([1.0, 0.0, LINK_Z_CENTRE], quat_from_yaw(0.3))
    tilted = make_pose([1.0, 0.0, LINK_Z_CENTRE], [0.0, np.sin(0.5), 0.0, np.cos(0.5)])
    high = make_pose([1.0, 0.0, LINK_Z_CENTRE + 0.2], quat_from_yaw(0.3))
    projected, ok = project_to_reachable(np.stack([upright, tilted, high]))
    assert ok.tolist() == [True, False, False]
    np.testing.assert_allclose(projected[0], upright, atol=1e-12)


def test_collision_with_points_in_the_body():
    link_pose = make_pose([1.0, 0.0, LINK_Z_CENTRE])
    inside_body = np.array([[0.8, 0.0, 0.1]])
    ahead = np.array([[1.05, 0.0, 0.1]])
    assert collides_with_object(link_pose, Link.FRONT, inside_body).all()
    assert not collides_with_object(link_pose, Link.FRONT, ahead).any()


def test_curvature_widening_and_failure(synthetic):
    model = synthetic[0].contact_models[Link.FRONT]
    features, _ = cuboid_shot()
    odd = dataclasses.replace(features, curvatures=features.curvatures + 0.02)  # unlike the cube
    qd = build_query_density(model, odd, rng=0)
    assert len(qd.link_poses) > 0
    far = dataclasses.replace(features, curvatures=features.curvatures + 100.0)
    with pytest.raises(LearningError, match="resembles"):
        build_query_density(model, far, QuerySettings(max_widenings=2), rng=0)


def test_seeded_and_deterministic(synthetic):
    model = synthetic[0].contact_models[Link.FRONT]
    features, _ = cuboid_shot()
    a = build_query_density(model, features, rng=5).best(10)
    b = build_query_density(model, features, rng=5).best(10)
    np.testing.assert_array_equal(a.link_poses, b.link_poses)


def test_contact_frame_annealing_finds_the_best_feature(synthetic):
    model = synthetic[0].contact_models[Link.FRONT]
    features, _ = cuboid_shot()
    lp = build_query_density(model, features, rng=0).best(1).link_poses[0]
    cf = choose_contact_frame(model, features, lp, rng=1)
    d = distance_to_link_face(features.positions, lp, Link.FRONT)
    cand = np.flatnonzero(d <= 0.01)
    scores = model.log_density(relative(contact_frames(features.poses[cand]), lp),
                               features.curvatures[cand])  # fmt: skip
    assert cf.index in cand
    # Annealing is approximate: it must land within 0.5 nats of the exhaustive optimum and
    # in the best tenth of the candidates.
    assert cf.log_q >= scores.max() - 0.5
    assert cf.log_q >= np.quantile(scores, 0.9) - 1e-9
    np.testing.assert_allclose(relative(cf.frame, lp), cf.u, atol=1e-12)
    far = lp.copy()
    far[0] -= 1.0
    with pytest.raises(LearningError, match="does not touch"):
        choose_contact_frame(model, features, far, rng=1)


def test_environment_frames_near_the_ground(synthetic):
    env = synthetic[0].environment_model
    features, _ = cuboid_shot()
    ef = sample_environment_frames(env, features, 5, rng=0)
    assert len(ef) == 5 and len(set(ef.index.tolist())) == 5
    assert np.all(features.positions[ef.index, 2] < 0.1)
    with pytest.raises(LearningError, match="near the ground"):
        sample_environment_frames(env, features, 100_000, rng=0)
