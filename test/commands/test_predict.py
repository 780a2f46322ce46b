"""``pioneer-push predict`` against a real predictor node over DDS."""

from __future__ import annotations

import json
import time

import pytest

rclpy = pytest.importorskip("rclpy")

from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402

from pioneer_push_predictor.cli import main  # noqa: E402
from pioneer_push_predictor.learning.synthetic import synthetic_cube_shot  # noqa: E402
from pioneer_push_predictor.ros.pointcloud2 import features_to_cloud  # noqa: E402
from pioneer_push_predictor.ros.predictor_node import LATCHED_QOS, PredictorNode  # noqa: E402


def _predictor(ros, model_path):
    overrides = [Parameter("model_path", value=str(model_path))]
    return ros.add(PredictorNode(context=ros.context, parameter_overrides=overrides))


def _predictor_with_features(ros, model_path):
    """A predictor node that has received the synthetic cube shot's features."""
    node = _predictor(ros, model_path)
    helper = ros.add(rclpy.create_node("feature_source", context=ros.context))
    publisher = helper.create_publisher(PointCloud2, "surface_features", LATCHED_QOS)
    features, _ = synthetic_cube_shot(rng=0)
    publisher.publish(features_to_cloud(features, "odom", helper.get_clock().now().to_msg()))
    deadline = time.monotonic() + 20.0
    while node.features_received == 0:
        assert time.monotonic() < deadline, "features never reached the predictor"
        time.sleep(0.02)
    return node


def test_predict_prints_the_refusal_as_json(ros, capsys, tmp_path):
    _predictor(ros, tmp_path / "missing.npz")
    code = main(["predict", "--link", "front", "--timeout", "20", "--json"])
    answer = json.loads(capsys.readouterr().out)
    assert code == 1
    assert answer["success"] is False and answer["message"].startswith("no model at")


def test_predict_prints_the_answer(ros, capsys, small_model_file):
    _predictor_with_features(ros, small_model_file)
    code = main(["predict", "--env-contacts", "3", "--predictions", "3", "--timeout", "20"])
    out = capsys.readouterr().out
    assert code == 0, out
    assert "3 predictions, best first" in out and "robot start" in out


def test_predict_names_a_predictor_without_env_contacts(ros, capsys, small_model_file):
    # --env-contacts used to default to 3, which the node refuses for every named
    # predictor without 3 environment experts (baseline, ro, physics): "contradicts".
    _predictor_with_features(ros, small_model_file)
    for name in ("ro", "baseline"):
        code = main(["predict", "--predictor", name, "--timeout", "20", "--json"])
        answer = json.loads(capsys.readouterr().out)
        assert code == 0, answer["message"]
        assert answer["success"] is True and answer["message"].startswith(name)


def test_env_contacts_default_follows_the_predictor():
    from pioneer_push_predictor.cli import build_parser
    from pioneer_push_predictor.commands.predict import env_contacts

    parse = build_parser().parse_args
    assert env_contacts(parse(["predict"])) == 3
    assert env_contacts(parse(["predict", "--predictor", "ro"])) == 0
    assert env_contacts(parse(["predict", "--predictor", "ro3oe", "--env-contacts", "3"])) == 3
    assert env_contacts(parse(["predict", "--env-contacts", "-2"])) == 0


def test_predict_without_service_says_so(capsys):
    code = main(["predict", "--service", "/nobody_here", "--timeout", "1"])
    assert code == 2
    assert "no answer from /nobody_here" in capsys.readouterr().err
