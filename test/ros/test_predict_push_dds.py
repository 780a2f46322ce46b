"""A real DDS round trip: a client calls ``/predict_push`` on a predictor without a model."""

from __future__ import annotations

import pytest

rclpy = pytest.importorskip("rclpy")
from pioneer_push_predictor_interfaces.srv import PredictPush  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from pioneer_push_predictor.ros.client import call  # noqa: E402
from pioneer_push_predictor.ros.predictor_node import PredictorNode  # noqa: E402

CALL_TIMEOUT_S = 20.0


def test_predict_push_round_trip_without_model(ros, tmp_path):
    missing = tmp_path / "no_model.npz"
    ros.add(
        PredictorNode(
            context=ros.context, parameter_overrides=[Parameter("model_path", value=str(missing))]
        )
    )
    client_node = ros.add(rclpy.create_node("test_client", context=ros.context))
    client = client_node.create_client(PredictPush, "predict_push")
    assert client.wait_for_service(timeout_sec=CALL_TIMEOUT_S), "service never appeared"

    request = PredictPush.Request(link="front", duration=4.0)
    request.action.linear.x = 0.1
    response = call(client, request, CALL_TIMEOUT_S)

    assert response.success is False
    assert response.message.startswith(f"no model at {missing}")
