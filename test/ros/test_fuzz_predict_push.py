"""Fuzzing request validation: generated PredictPush requests are answered or refused, with why.

Each generated ``PredictPush.Request`` goes through :func:`validate_request` (the node's
and the command line's check) the way the node reads it, and through ``predictor_node``'s
service callback. A request is either turned into a :class:`PushRequest` that keeps every
limit, or refused with a :class:`RequestError` naming what to change; the node answers
``success: false`` with that same reason (here it has no model, so valid requests are
refused for that, in words too). Nothing else may come out. ``FUZZ_EXAMPLES`` raises the
number of examples (``scripts/fuzz.sh``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("rclpy")
from fuzz_strategies import examples, predict_push_request
from hypothesis import HealthCheck, example, given, settings
from pioneer_push_predictor_interfaces.srv import PredictPush
from rclpy.parameter import Parameter

from pioneer_push_predictor.push_request import (
    PushRequest,
    RequestError,
    RequestLimits,
    validate_request,
)
from pioneer_push_predictor.robot import Link
from pioneer_push_predictor.ros import conversions as conv

LIMITS = RequestLimits()
COUNTS = {"accepted": 0, "refused": 0}


def _validate(request: PredictPush.Request) -> PushRequest:
    a = request.action
    return validate_request(
        link=request.link,
        linear=[a.linear.x, a.linear.y, a.linear.z],
        angular=[a.angular.x, a.angular.y, a.angular.z],
        duration=request.duration,
        num_env_contacts=request.num_env_contacts,
        num_predictions=request.num_predictions,
        use_link_pose=request.use_link_pose,
        link_pose=conv.pose_from_msg(request.link_pose) if request.use_link_pose else None,
        limits=LIMITS,
    )


def _request(link: str, q: tuple[float, float, float, float]) -> PredictPush.Request:
    """A good push from a given link pose whose orientation is ``q``."""
    from pioneer_push_predictor.robot import LINK_Z_CENTRE

    request = PredictPush.Request(link=link, duration=4.0, num_env_contacts=3)
    request.action.linear.x = 0.1
    request.use_link_pose = True
    request.link_pose.position.x, request.link_pose.position.z = 1.0, LINK_Z_CENTRE
    o = request.link_pose.orientation
    o.x, o.y, o.z, o.w = q
    return request


@pytest.fixture(scope="module")
def node(tmp_path_factory):
    import rclpy

    from pioneer_push_predictor.ros.predictor_node import PredictorNode

    context = rclpy.context.Context()
    rclpy.init(context=context)
    missing = tmp_path_factory.mktemp("fuzz") / "no_model.npz"
    predictor = PredictorNode(
        context=context, parameter_overrides=[Parameter("model_path", value=str(missing))]
    )
    yield predictor
    predictor.destroy_node()
    rclpy.shutdown(context=context)


@settings(
    max_examples=examples(1000),
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(request=predict_push_request())
@example(request=_request(link="front", q=(1e308, 0.0, 0.0, 0.0)))  # its norm overflows
@example(request=_request(link="side", q=(0.0, 0.0, 1e200, 1e200)))
@example(request=_request(link="front", q=(0.0, 0.0, 1e-200, 1e-200)))  # its norm underflows
def test_requests_are_accepted_within_limits_or_refused_with_a_reason(node, request):
    try:
        push = _validate(request)
    except RequestError as err:
        reason = str(err)
        assert reason.strip() and "\n" not in reason
        COUNTS["refused"] += 1
    else:
        reason = None
        COUNTS["accepted"] += 1
        assert push.link in (None, *Link)
        assert 0.0 < push.linear_x <= LIMITS.max_linear_speed
        assert abs(push.angular_z) <= LIMITS.max_angular_speed
        assert 0.0 < push.duration <= LIMITS.max_duration and math.isfinite(push.duration)
        assert 0 <= push.num_env_contacts <= LIMITS.max_env_contacts
        assert 1 <= push.num_predictions <= LIMITS.max_predictions
        if push.link_pose is not None:
            assert push.link is not None
            assert np.isfinite(push.link_pose).all()
            assert np.linalg.norm(push.link_pose[3:]) == pytest.approx(1.0)
    response = node._on_predict(request, PredictPush.Response())  # must not raise
    assert response.success is False and response.message.strip()
    assert "internal error" not in response.message
    if reason is not None:
        assert response.message == reason
    else:
        assert response.message.startswith("no model at")


def test_both_outcomes_were_exercised():
    # Runs after the fuzz test above (pytest keeps the file's order).
    assert COUNTS["accepted"] >= 0.05 * examples(1000), COUNTS
    assert COUNTS["refused"] >= 0.05 * examples(1000), COUNTS
