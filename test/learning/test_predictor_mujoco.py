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
