"""Motion models: conjugation, conditional weights, dataset conversion, errors."""

import numpy as np
import pytest

from pioneer_push_predictor.geometry import (
    compose,
    inverse,
    make_pose,
    quat_from_yaw,
    random_poses,
)
from pioneer_push_predictor.learning import (
    STRAIGHT,
    Action,
    LearningError,
    TrainingPush,
    find_motion_model,
    frame_motion_from_object_poses,
)
from pioneer_push_predictor.learning.motion import features_to_world
from pioneer_push_predictor.robot import Link, link_pose_from_base


def test_conjugation_maps_frame_motion_to_object_motion(synthetic):
    model = synthetic[0]
    gen = np.random.default_rng(0)
    b, v, m_b = random_poses(gen, (3,), 0.5)
    h = compose(inverse(v), b)
    ro = find_motion_model(model.motion_models, Link.FRONT, STRAIGHT, "robot")
    expert = ro.expert(ro.u[0], ro.r[0], h)
    m_v = expert.frame_motion(m_b)
    # b' = v ∘ m_v ∘ h = b ∘ m_b (paper §III-B).
    np.testing.assert_allclose(compose(compose(v, m_v), h), compose(b, m_b), atol=1e-12)
    np.testing.assert_allclose(expert.object_motion(m_v), m_b, atol=1e-12)
    # And the data path: m_v from object poses equals the conjugation.
    np.testing.assert_allclose(
        frame_motion_from_object_poses(v, b, compose(b, m_b)), m_v, atol=1e-12
    )


def test_conditional_weights_and_expert_density(synthetic):
    model = synthetic[0]
    ro = find_motion_model(model.motion_models, Link.FRONT, STRAIGHT, "robot")
    logw = ro.conditional_log_weights(ro.u[3], ro.r[3])
    assert np.exp(logw).sum() == pytest.approx(1.0)
    # A contact far from every training contact still gives a proper (finite) mixture.
    far = ro.u[3].copy()
    far[:3] += 5.0
    logw_far = ro.conditional_log_weights(far, ro.r[3] + 10.0)
    assert np.all(np.isfinite(logw_far)) and np.exp(logw_far).sum() == pytest.approx(1.0)
    expert = ro.expert(ro.u[3], ro.r[3], make_pose(np.zeros(3)))
    samples = expert.sample(500, rng=1)
    inside = expert.log_density(samples)
    outside = expert.log_density(compose(samples, make_pose([0.3, 0.0, 0.0])))
    assert np.all(np.isfinite(outside)) and np.median(inside) > np.median(outside) + 10


def test_unknown_action_is_refused_with_the_known_ones(synthetic):
    model = synthetic[0]
    with pytest.raises(LearningError, match=r"known: vx=0.1 m/s, wz=-10 deg/s"):
        find_motion_model(model.motion_models, Link.FRONT, Action(0.2, 0.0, 4.0), "robot")


def test_training_push_from_dataset_row(synthetic):
    _, _, features, cube_pose = synthetic
    local = features_to_world(features, inverse(cube_pose))
    robot = make_pose([0.3, 0.1, 0.0], quat_from_yaw(0.2))
    start = make_pose([0.8, 0.2, 0.1], quat_from_yaw(0.5))
    push = TrainingPush.from_dataset(robot, "front", [0.1, 0.0], 4.0, 0.2, start, start, local)
    np.testing.assert_allclose(push.link_pose, link_pose_from_base(robot, Link.FRONT))
    assert push.action == STRAIGHT and push.link is Link.FRONT
    # Features moved rigidly: relative to the object they are where they were on the cube.
    np.testing.assert_allclose(
        compose(inverse(start), push.features.poses)[:, :3],
        compose(inverse(cube_pose), features.poses)[:, :3],
        atol=1e-12,
    )
    with pytest.raises(LearningError, match="features or a contact frame"):
        TrainingPush(Link.FRONT, robot, STRAIGHT, 0.2, start, start)


def test_motion_models_condition_on_the_contact_models_curvature_bandwidth(synthetic):
    model = synthetic[0]
    for mm in model.motion_models:
        source = model.contact_models[mm.link] if mm.kind == "robot" else model.environment_model
        np.testing.assert_allclose(mm.sigma_r, mm.bandwidths.curvature_factor * source.sigma_r)


def test_transported_motions_remove_a_linear_trend_and_leave_the_rest():
    """Kernel motions that grow linearly with their contact's offset from the query are
    moved to what they would be at the query: their spread about the trend remains, the
    trend is gone; with ridge 0 (off) they are returned as they are."""
    from pioneer_push_predictor.geometry.se3 import quat_from_rotvec, quat_to_rotvec
    from pioneer_push_predictor.learning.motion import transported_motions

    gen = np.random.default_rng(0)
    n = 200
    dx = gen.normal(size=(n, 2))
    yaw = 0.1 + 0.05 * dx[:, 0] + gen.normal(0.0, 0.002, n)
    pos = np.column_stack([0.2 + 0.03 * dx[:, 1], 0.01 * dx[:, 0], np.zeros(n)])
    pos += gen.normal(0.0, 0.001, (n, 3))
    m = np.column_stack([pos, quat_from_rotvec(np.column_stack([0 * yaw, 0 * yaw, yaw]))])
    log_w = np.full(n, -np.log(n))
    out = transported_motions(m, log_w, dx, ridge=1e-3)
    assert np.std(out[:, 0]) < 0.002 and np.mean(out[:, 0]) == pytest.approx(0.2, abs=1e-3)
    assert np.std(out[:, 1]) < 0.002
    assert np.std(quat_to_rotvec(out[:, 3:])[:, 2]) < 0.003
    assert transported_motions(m, log_w, dx, ridge=0.0) is m
