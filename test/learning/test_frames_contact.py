"""Contact frames and contact models on an analytic camera shot of the cube."""

import numpy as np
import pytest

from pioneer_push_predictor.geometry import (
    compose,
    make_pose,
    quat_from_yaw,
    quat_to_matrix,
    transform_points,
)
from pioneer_push_predictor.learning import (
    ContactSettings,
    EnvironmentContactModel,
    LearningError,
    LinkContactModel,
    contact_frames,
    ground_frames,
    learn_environment_contact_model,
    learn_robot_contact_model,
)
from pioneer_push_predictor.learning.synthetic import (
    CUBE_SIZE,
    face_contact_link_pose,
    synthetic_cube_shot,
)
from pioneer_push_predictor.robot import Link


def test_contact_frames_keep_the_normal_and_point_x_up_on_vertical_faces():
    features, _ = synthetic_cube_shot(0)
    frames = contact_frames(features.poses)
    r_in = quat_to_matrix(features.poses[:, 3:])
    r_out = quat_to_matrix(frames[:, 3:])
    np.testing.assert_allclose(r_out[:, :, 2], r_in[:, :, 2], atol=1e-9)
    np.testing.assert_allclose(frames[:, :3], features.poses[:, :3])
    side = np.abs(r_in[:, 2, 2]) < 0.1
    np.testing.assert_allclose(r_out[side, 2, 0], 1.0, atol=1e-9)  # x = world up
    # Independent of the feature's own (ambiguous) rotation about the normal.
    spun = compose(features.poses, make_pose(np.zeros(3), quat_from_yaw(1.234)))
    np.testing.assert_allclose(np.abs(contact_frames(spun)[side, 3:] @ [1, 1, 1, 1]),
                               np.abs(frames[side, 3:] @ [1, 1, 1, 1]), atol=1e-9)  # fmt: skip
    top = ~side
    np.testing.assert_allclose(np.linalg.det(r_out[top]), 1.0, atol=1e-9)


def test_ground_frames_sit_below_the_features_upright():
    features, _ = synthetic_cube_shot(0)
    g = ground_frames(features.poses)
    np.testing.assert_allclose(g[:, 2], 0.0)
    np.testing.assert_allclose(g[:, :2], features.poses[:, :2])
    np.testing.assert_allclose(quat_to_matrix(g[:, 3:])[:, :, 2], [[0, 0, 1]] * len(g), atol=1e-9)


@pytest.mark.parametrize("link", [Link.FRONT, Link.SIDE])
def test_robot_contact_model_from_full_contact(link):
    features, pose = synthetic_cube_shot(0)
    lp = face_contact_link_pose(CUBE_SIZE, pose, 1, link)
    model = learn_robot_contact_model(features, lp, link)
    assert isinstance(model, LinkContactModel) and model.link is link and len(model) >= 50
    assert model.weights.sum() == pytest.approx(1.0)
    # Kernels of the touched face (most of them; the rest are top-edge features within the
    # receptive field): link origin on the face plane, link x into the face (−normal).
    on_face = np.abs(model.u[:, 2]) < 1e-9
    assert on_face.mean() > 0.85
    x_link = quat_to_matrix(model.u[on_face, 3:])[:, :, 0]
    np.testing.assert_allclose(x_link, [[0, 0, -1]] * int(on_face.sum()), atol=1e-9)
    # Only features under the link face (± the 1 cm receptive field), on a 1 cm grid.
    width = 0.30 if link is Link.FRONT else 0.12
    assert len(model) <= 1.15 * (min(width + 0.02, 0.2) / 0.01) * (0.18 / 0.01)
    assert np.all(np.isfinite(model.log_density(model.u, model.r)))


def test_robot_contact_model_refuses_a_link_that_does_not_touch():
    features, pose = synthetic_cube_shot(0)
    lp = face_contact_link_pose(CUBE_SIZE, pose, 1, Link.FRONT)
    lp[:3] = transform_points(lp, [-0.05, 0.0, 0.0])  # 5 cm back
    with pytest.raises(LearningError, match="full contact"):
        learn_robot_contact_model(features, lp, Link.FRONT)


def test_environment_contact_model_binary_weights_near_the_ground():
    features, _ = synthetic_cube_shot(0)
    model = learn_environment_contact_model(features, rng=0)
    assert isinstance(model, EnvironmentContactModel) and not hasattr(model, "link")
    np.testing.assert_allclose(model.weights, 1.0 / len(model))
    # u: the ground frame is straight below the feature (contact-frame x = up): (−height, 0, 0).
    assert np.all((model.u[:, 0] < 0.0) & (model.u[:, 0] > -0.05))
    np.testing.assert_allclose(model.u[:, 1:3], 0.0, atol=1e-9)
    with pytest.raises(LearningError, match="ground"):
        learn_environment_contact_model(features, ContactSettings(env_cutoff=0.001), rng=0)
