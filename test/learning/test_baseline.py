"""The §V-C baseline, linear and angular variants, exactly as the paper writes them."""

import numpy as np
import pytest

from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
from pioneer_push_predictor.learning import STRAIGHT, TURN_LEFT, TURN_RIGHT, BaselinePredictor
from pioneer_push_predictor.robot import Link, link_pose_from_base


@pytest.mark.parametrize(("action", "angle"), [(STRAIGHT, 0.0), (TURN_LEFT, np.deg2rad(10)),
                                               (TURN_RIGHT, -np.deg2rad(10))])  # fmt: skip
def test_baseline_translates_the_true_com_along_the_command(action, angle):
    yaw = 0.7
    base = make_pose([0.2, -0.1, 0.0], quat_from_yaw(yaw))
    link_pose = link_pose_from_base(base, Link.FRONT)
    obj = make_pose([0.6, 0.3, 0.1], quat_from_yaw(1.1))
    p = BaselinePredictor().predict(action, link=Link.FRONT, link_pose=link_pose,
                                    true_object_pose=obj)  # fmt: skip
    expected = obj[:3] + 0.4 * np.array([np.cos(yaw + angle), np.sin(yaw + angle), 0.0])
    np.testing.assert_allclose(p.object_poses[0, :3], expected, atol=1e-12)
    np.testing.assert_allclose(p.object_poses[0, 3:], obj[3:])  # orientation unchanged
    np.testing.assert_allclose(p.robot_pose, base, atol=1e-12)
    assert p.log_likelihoods.tolist() == [0.0]
