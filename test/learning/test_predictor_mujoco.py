"""RO+kOE on a model trained in the MuJoCo world (test/mujoco_model.py) agrees with RO.

Regression: object–environment experts used to pick, by curvature noise alone, kernels of a
face other than the one their frame was on, and vetoed the true motion; RO+3OE then
predicted the cube moving sideways with a log-likelihood near −1000 for half the seeds.
"""

import numpy as np
import pytest

from pioneer_push_predictor.features import extract_features
from pioneer_push_predictor.geometry import make_pose, quat_from_yaw, relative
from pioneer_push_predictor.learning import STRAIGHT, PushPredictor, load_model
from pioneer_push_predictor.sim import World, viewing_pose

#: A straight push of 0.1 m/s for 4 s moves the cube about this far (m) along the push.
PUSH_LENGTH = STRAIGHT.linear_x * STRAIGHT.duration
#: Largest sideways motion (m) that still counts as "along the push".
SIDEWAYS_TOL = 0.05
#: RO+3OE may score lower than RO by at most this (nats): no expert vetoes the motion.
LOG_LIKELIHOOD_DROP = 20.0
SEEDS = range(10)


@pytest.fixture(scope="module")
def cube_head_on():
    """Features of the training cube 1 m ahead, one face turned to the camera."""
    world = World.from_object("training_cube")
    pose = make_pose([1.0, 0.0, world.spec.rest_height], quat_from_yaw(0.0))
    world.place(viewing_pose(pose, heading=0.0), pose, world.friction)
    return extract_features(world.depth_cloud(0), world.camera_pose(), rng=0)


@pytest.mark.parametrize("seed", SEEDS)
def test_environment_experts_agree_with_the_robot_expert(small_model_file, cube_head_on, seed):
    predictor = PushPredictor(load_model(small_model_file))
    ro = predictor.predict(cube_head_on, STRAIGHT, link="front", rng=seed)
    oe = predictor.predict(cube_head_on, STRAIGHT, link="front", num_env_contacts=3, rng=seed)
    np.testing.assert_allclose(oe.link_pose, ro.link_pose)
    start = relative(oe.robot_pose, oe.initial_object_pose)[:2]
    ahead, sideways = relative(oe.robot_pose, oe.object_poses[0])[:2] - start
    assert ahead == pytest.approx(PUSH_LENGTH, abs=0.1), (ahead, sideways)
    assert abs(sideways) < SIDEWAYS_TOL, (ahead, sideways)
    assert oe.log_likelihoods[0] > ro.log_likelihoods[0] - LOG_LIKELIHOOD_DROP


def test_the_support_contact_frame_faces_the_push_on_a_cylinder():
    """On a cylinder pushed off its centre line the contact model's likeliest feature may
    lie beside the touched point; the support choice takes the feature whose inward normal
    is (within a few degrees) the push direction, and the curved set of the shipped model
    predicts with it."""
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import (
        full_contact_link_pose,
        object_pose_on_ground,
        take_shot,
    )
    from pioneer_push_predictor.geometry import compose, quat_rotate
    from pioneer_push_predictor.learning.query import (
        SUPPORT_ANGLE,
        contact_candidates,
        support_contact_frame,
    )
    from pioneer_push_predictor.predictors import PredictorResources, PushQuery, build_predictor
    from pioneer_push_predictor.robot import Link
    from pioneer_push_predictor.sim import load_object

    model = load_model(shipped_model_path())
    assert model.curved is not None
    world = World(load_object("training_cylinder"))
    shot = take_shot(world, object_pose_on_ground(world, 1.1, 0.1, 0.3), 0.1, 2)
    centred = full_contact_link_pose(world, shot, Link.FRONT)
    # The link 6 cm to its left of the cylinder's centre line.
    link_pose = compose(centred, make_pose([0.0, 0.06, 0.0], quat_from_yaw(0.0)))
    push = quat_rotate(link_pose[3:], np.array([1.0, 0.0, 0.0]))
    settings = model.curved.settings
    contact = model.curved.contact_models[Link.FRONT]
    candidates = contact_candidates(contact, shot.features, link_pose, settings.query,
                                    settings.contact)  # fmt: skip
    inward = -quat_rotate(candidates.frames[:, 3:], np.array([0.0, 0.0, 1.0]))
    assert np.degrees(np.arccos(np.clip(inward @ push, -1, 1))).max() > 10.0  # a choice
    cf = support_contact_frame(contact, shot.features, link_pose, candidates)
    normal = -quat_rotate(cf.frame[3:], np.array([0.0, 0.0, 1.0]))
    best = np.arccos(np.clip((inward @ push).max(), -1.0, 1.0))
    assert np.arccos(np.clip(normal @ push, -1.0, 1.0)) <= best + SUPPORT_ANGLE + 1e-9
    ro = build_predictor("ro", PredictorResources(model=model))
    query = PushQuery(shot.features, Link.FRONT, link_pose, STRAIGHT)
    pred = ro.predict(query, np.random.default_rng(0))
    assert pred.notes["model_set"] == "curved"
    used = -quat_rotate(pred.contact_frame[3:], np.array([0.0, 0.0, 1.0]))
    assert np.degrees(np.arccos(np.clip(used @ push, -1.0, 1.0))) < 8.0
