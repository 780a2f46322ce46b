"""Fuzzing the point-cloud edges: generated PointCloud2 messages never crash a decoder or a node.

Every message either decodes to arrays of the promised shape or is refused with a
:class:`CloudLayoutError` that says why. The same message then goes into the node's
subscription callback (what the executor calls for each message; an exception escaping
there would take the node down): ``pointcloud_node`` for camera clouds, ``predictor_node``
for ``/surface_features``. Each message must be counted exactly once as used or rejected,
and no rejection may be an "unexpected" one (an exception the node did not anticipate).
Degenerate feature sets that pass decoding go on through the predictor's query poses and a
prediction. ``FUZZ_EXAMPLES`` raises the number of examples (``scripts/fuzz.sh``).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy")
from fuzz_strategies import FEATURE_FIELDS, examples, pointcloud2
from hypothesis import HealthCheck, given, settings
from nav_msgs.msg import Odometry
from rclpy.parameter import Parameter

from pioneer_push_predictor.features import FeaturesError
from pioneer_push_predictor.push_request import validate_request
from pioneer_push_predictor.push_service import (
    PredictionError,
    PushService,
    features_from_arrays,
)
from pioneer_push_predictor.ros import conversions as conv
from pioneer_push_predictor.ros.pointcloud2 import (
    CloudLayoutError,
    cloud_to_features,
    cloud_to_xyz,
)

FUZZ = settings(
    max_examples=examples(1000),
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.data_too_large,
        HealthCheck.function_scoped_fixture,
    ],
)
#: Decoded or refused, per decoder (checked at the end: both paths must be exercised).
OUTCOMES: dict[str, dict[str, int]] = {}


def _count(decoder: str, outcome: str) -> None:
    OUTCOMES.setdefault(decoder, {"decoded": 0, "refused": 0})[outcome] += 1


@pytest.fixture(scope="module")
def context():
    import rclpy

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.shutdown(context=ctx)


@pytest.fixture(scope="module")
def cloud_node(context):
    from pioneer_push_predictor.ros.pointcloud_node import PointCloudNode

    node = PointCloudNode(context=context, parameter_overrides=[Parameter("odom_wait", value=0.0)])
    for k in range(23):  # odometry 0 … 11 s (the generated stamps lie in 0 … 11 s)
        odom = Odometry()
        odom.header.stamp = conv.time_to_msg(0.5 * k)
        odom.pose.pose.orientation.w = 1.0
        node._on_odom(odom)
    yield node
    node.destroy_node()


@pytest.fixture(scope="module")
def predictor_node(context, tmp_path_factory):
    from pioneer_push_predictor.ros.predictor_node import PredictorNode

    missing = tmp_path_factory.mktemp("fuzz") / "no_model.npz"
    node = PredictorNode(
        context=context, parameter_overrides=[Parameter("model_path", value=str(missing))]
    )
    yield node
    node.destroy_node()


@FUZZ
@given(msg=pointcloud2())
def test_camera_clouds_decode_or_say_why(cloud_node, msg):
    try:
        xyz = cloud_to_xyz(msg)
    except CloudLayoutError as err:
        assert str(err).strip(), "a refusal without a reason"
        _count("xyz", "refused")
    else:
        assert xyz.shape == (msg.height, msg.width, 3)
        assert xyz.dtype == np.float32 and xyz.dtype.isnative
        with np.errstate(all="ignore"):
            np.asarray(xyz).sum()  # every element readable
        _count("xyz", "decoded")
    before = cloud_node.published + cloud_node.rejected
    cloud_node._on_cloud(msg)  # must not raise
    assert cloud_node.published + cloud_node.rejected == before + 1
    assert "unexpected" not in cloud_node.last_rejection, cloud_node.last_rejection


@FUZZ
@given(msg=pointcloud2(names=FEATURE_FIELDS, frame_id="odom"))
def test_feature_clouds_decode_or_say_why(predictor_node, msg):
    try:
        poses, curvatures = cloud_to_features(msg)
    except CloudLayoutError as err:
        assert str(err).strip()
        _count("features", "refused")
    else:
        n = msg.height * msg.width
        assert poses.shape == (n, 7) and curvatures.shape == (n, 2)
        assert poses.dtype == np.float64
        _count("features", "decoded")
    before = predictor_node.features_received + predictor_node.features_rejected
    predictor_node._on_features(msg)  # must not raise
    assert predictor_node.features_received + predictor_node.features_rejected == before + 1


def test_both_paths_were_exercised():
    # Runs after the two fuzz tests above (pytest keeps the file's order).
    for name in ("xyz", "features"):
        seen = OUTCOMES.get(name, {})
        assert seen.get("decoded", 0) >= 0.05 * examples(1000), OUTCOMES
        assert seen.get("refused", 0) >= 0.05 * examples(1000), OUTCOMES


def _features(positions, curvatures=None):
    n = len(positions)
    poses = np.zeros((n, 7))
    poses[:, :3] = positions
    poses[:, 6] = 1.0
    curv = np.zeros((n, 2)) if curvatures is None else curvatures
    return features_from_arrays(poses, curv, stamp=0.0)


DEGENERATE = {
    "identical points": np.tile([1.0, 0.0, 0.1], (5, 1)),
    "a vertical line": np.c_[np.ones(6), np.zeros(6), np.linspace(0.0, 0.2, 6)],
    "a horizontal line": np.c_[np.linspace(1.0, 1.2, 6), np.zeros(6), np.full(6, 0.1)],
    "three points": np.array([[1.0, 0.0, 0.0], [1.1, 0.05, 0.1], [1.0, 0.1, 0.2]]),
    "far away": np.random.default_rng(0).normal(size=(20, 3)) * 0.05 + [1e9, 0.0, 0.1],
    "huge": np.random.default_rng(1).normal(size=(20, 3)) * 1e38,
    "under the ground": np.random.default_rng(2).normal(size=(20, 3)) * 0.05 + [1, 0, -5],
}


@pytest.mark.parametrize("name", list(DEGENERATE))
def test_degenerate_features_are_refused_or_answered(name, tiny_model):
    from pioneer_push_predictor.learning import PushPredictor, load_model
    from pioneer_push_predictor.learning.predictor import DEFAULT_BUDGET

    try:
        features = _features(DEGENERATE[name])
    except FeaturesError as err:
        assert str(err).strip()
        return
    service = PushService(PushPredictor(load_model(tiny_model), DEFAULT_BUDGET))
    seen = service.set_features(features, received=0.0)
    request = validate_request(
        link="", linear=[0.1, 0.0, 0.0], angular=[0.0, 0.0, 0.0], duration=4.0,
        num_env_contacts=3, num_predictions=5, use_link_pose=False, link_pose=None,
    )  # fmt: skip
    try:
        service.query_poses(seen, 5)
        _, prediction = service.predict(request, now=0.0)
    except (PredictionError, ValueError) as err:  # a refusal with a reason
        assert str(err).strip()
        return
    assert np.isfinite(prediction.object_poses).all()
    assert np.isfinite(prediction.log_likelihoods).all()


def test_implausible_features_are_refused_with_a_reason():
    rng = np.random.default_rng(3)
    positions = rng.normal(size=(30, 3)) * 0.05 + [1.0, 0.0, 0.1]
    with pytest.raises(FeaturesError, match="curvature descriptor"):
        _features(positions, np.full((30, 2), 1e30))
    with pytest.raises(FeaturesError, match="from the odom origin"):
        _features(positions * 1e38)
    with pytest.raises(FeaturesError, match="one vertical line"):
        _features(DEGENERATE["identical points"])
