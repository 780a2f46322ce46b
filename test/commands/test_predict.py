"""``pioneer-push predict`` against a real predictor node over DDS."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("rclpy")

from pioneer_push_predictor.cli import main
from pioneer_push_predictor.ros.predictor_node import NO_MODEL_MESSAGE, PredictorNode


def test_predict_prints_the_refusal_as_json(ros, capsys):
    ros.add(PredictorNode(context=ros.context))
    code = main(["predict", "--link", "front", "--timeout", "20", "--json"])
    answer = json.loads(capsys.readouterr().out)
    assert code == 1
    assert answer["success"] is False and answer["message"] == NO_MODEL_MESSAGE


def test_predict_without_service_says_so(capsys):
    code = main(["predict", "--service", "/nobody_here", "--timeout", "1"])
    assert code == 2
    assert "no answer from /nobody_here" in capsys.readouterr().err
