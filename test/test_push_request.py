"""Every refused request says what to change; good requests come back normalised."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pioneer_push_predictor.geometry import quat_from_yaw
from pioneer_push_predictor.push_request import RequestError, RequestLimits, validate_request
from pioneer_push_predictor.robot import LINK_Z_CENTRE, Link

GOOD = dict(
    link="front",
    linear=[0.1, 0.0, 0.0],
    angular=[0.0, 0.0, 0.0],
    duration=4.0,
    num_env_contacts=3,
    num_predictions=0,
    use_link_pose=False,
    link_pose=None,
)


def _with(**changes):
    return {**GOOD, **changes}


def test_good_request():
    r = validate_request(**GOOD)
    assert r.link is Link.FRONT and r.linear_x == 0.1 and r.num_predictions == 10
    assert validate_request(**_with(link="")).link is None
    assert validate_request(**_with(link=" Side ")).link is Link.SIDE


def test_link_pose_is_normalised():
    pose = np.r_[1.0, 2.0, LINK_Z_CENTRE, 2.0 * quat_from_yaw(0.3)]
    r = validate_request(**_with(use_link_pose=True, link_pose=pose))
    np.testing.assert_allclose(np.linalg.norm(r.link_pose[3:]), 1.0)


@pytest.mark.parametrize(
    ("changes", "match"),
    [
        ({"link": "back"}, "unknown link 'back'"),
        ({"linear": [math.nan, 0, 0]}, "non-finite"),
        ({"angular": [0, 0, math.inf]}, "non-finite"),
        ({"linear": [0.1, 0.2, 0]}, "only move with linear.x and angular.z"),
        ({"linear": [-0.1, 0, 0]}, "pushes forwards"),
        ({"linear": [0.0, 0, 0]}, "pushes forwards"),
        ({"linear": [5.0, 0, 0]}, "exceeds the Pioneer"),
        ({"angular": [0, 0, 3.0]}, "angular.z"),
        ({"duration": 0.0}, "duration is 0"),
        ({"duration": -1.0}, "duration is -1"),
        ({"duration": math.nan}, "duration is nan"),
        ({"duration": 1e6}, "exceeds the cap"),
        ({"num_predictions": 10_000}, "num_predictions 10000"),
        ({"num_env_contacts": 99}, "num_env_contacts 99"),
        ({"use_link_pose": True}, "no link_pose"),
        (
            {"use_link_pose": True, "link": "", "link_pose": np.r_[0, 0, 0.12, 0, 0, 0, 1]},
            "needs link 'front' or 'side'",
        ),
        ({"use_link_pose": True, "link_pose": np.r_[0, 0, 0.12, 0, 0, 0, 0]}, "unit quaternion"),
        ({"use_link_pose": True, "link_pose": np.r_[0, 0, 1.0, 0, 0, 0, 1]}, "cannot put"),
        (
            {"use_link_pose": True, "link_pose": np.r_[0, 0, LINK_Z_CENTRE, 0.5, 0, 0, 0.87]},
            "tilted",
        ),
        ({"use_link_pose": True, "link_pose": [1.0, 2.0]}, "finite pose"),
    ],
)
def test_refusals_say_why(changes, match):
    with pytest.raises(RequestError, match=match):
        validate_request(**_with(**changes))


def test_limits_are_configurable():
    with pytest.raises(RequestError, match="cap of 2"):
        validate_request(**_with(duration=4.0), limits=RequestLimits(max_duration=2.0))
