"""The chain client (``ros/client.py``) against real nodes over DDS: ``predictor_node`` for
predictions, refusals, stale shots and silence; the fake driver with ``push_executor`` for
reset, ground truth and an executed push."""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from pioneer_push_predictor_interfaces.action import ExecutePush  # noqa: E402
from pioneer_push_predictor_interfaces.srv import PredictPush  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402

from pioneer_push_predictor.features import extract_features  # noqa: E402
from pioneer_push_predictor.geometry import compose, make_pose, quat_from_yaw  # noqa: E402
from pioneer_push_predictor.ros import conversions as conv  # noqa: E402
from pioneer_push_predictor.ros.client import (  # noqa: E402
    ChainClient,
    ChainNames,
    PredictAnswer,
    Service,
    Stream,
    call,
    predict_request,
    wait_until,
)
from pioneer_push_predictor.ros.errors import NoAnswerError, RefusedError  # noqa: E402
from pioneer_push_predictor.ros.fake_pioneer_driver import FakePioneerDriver  # noqa: E402
from pioneer_push_predictor.ros.pointcloud2 import features_to_cloud  # noqa: E402
from pioneer_push_predictor.ros.predictor_node import LATCHED_QOS, PredictorNode  # noqa: E402
from pioneer_push_predictor.ros.push_executor import PushExecutor  # noqa: E402
from pioneer_push_predictor.sim import World, viewing_pose  # noqa: E402

TIMEOUT_S = 30.0
PUSH = predict_request((0.1, math.radians(10.0)), 4.0, num_env_contacts=3, num_predictions=5)


@pytest.fixture(scope="module")
def cylinder_features():
    """A MuJoCo shot of the cylinder: SurfaceFeatures in odom."""
    world = World.from_object("cylinder")
    pose = make_pose([1.2, 0.1, world.spec.rest_height], quat_from_yaw(0.0))
    world.place(viewing_pose(pose, heading=0.0), pose, 0.25)
    return extract_features(world.depth_cloud(1), world.camera_pose(), rng=1)


class Camera:
    """Publishes surface features as ``pointcloud_node`` does (latched)."""

    def __init__(self, ros) -> None:
        self.node = ros.add(rclpy.create_node("client_test_camera", context=ros.context))
        self.pub = self.node.create_publisher(PointCloud2, "/surface_features", LATCHED_QOS)

    def publish(self, features, stamp: float) -> None:
        self.pub.publish(features_to_cloud(features, "odom", conv.time_to_msg(stamp)))


def _predictor(ros, model_file) -> PredictorNode:
    overrides = [Parameter("model_path", value=str(model_file)), Parameter("seed", value=3)]
    return ros.add(PredictorNode(context=ros.context, parameter_overrides=overrides))


def test_client_predicts_through_a_real_predictor_node(ros, small_model_file, cylinder_features):
    _predictor(ros, small_model_file)
    camera = Camera(ros)
    with ChainClient(ros.context, name="client_test", streams=(Stream.FEATURES,),
                     timeout=TIMEOUT_S) as client:  # fmt: skip
        assert client.wait_for_server(Service.PREDICT), "no /predict_push"
        # Nothing seen yet: the node's refusal, with its status code.
        with pytest.raises(RefusedError) as refused:
            client.predict(PUSH)
        assert refused.value.status == PredictPush.Response.NO_OBJECT

        stamp = client.now()
        camera.publish(cylinder_features, stamp)
        features = client.features_after(stamp)
        np.testing.assert_allclose(features[:, :3], cylinder_features.positions, atol=1e-5)
        answer = client.predict(PUSH, after=stamp)

        assert answer.success and answer.status == PredictPush.Response.OK, answer.message
        assert answer.predictor == "ro3oe" and answer.link in ("front", "side")
        assert answer.object_stamp == pytest.approx(stamp, abs=1e-6)
        assert answer.predicted_object_poses.shape == (5, 7)
        assert answer.predicted_motions.shape == (5, 7)
        assert answer.log_likelihoods.shape == (5,) and answer.covariances.shape == (36 * 5,)
        assert np.all(np.diff(answer.log_likelihoods) <= 0.0), "best first"
        # The converted motions move the converted start pose onto the predictions.
        moved = compose(answer.predicted_motions, answer.object_pose)
        np.testing.assert_allclose(moved, answer.predicted_object_poses, atol=1e-6)
        np.testing.assert_allclose(answer.object_pose[:2], [1.2, 0.1], atol=0.06)

        # The same request through the bare service call gives the same kind of answer.
        raw = PredictAnswer.from_msg(call(client._server(Service.PREDICT), PUSH, TIMEOUT_S))
        assert raw.link == answer.link and raw.object_stamp == answer.object_stamp

        # A refusal about the shot it has: status and reason, not retried.
        with pytest.raises(RefusedError) as unknown:
            client.predict(predict_request((0.1, 0.0), 4.0, predictor="nope"), after=stamp)
        assert unknown.value.status == PredictPush.Response.BAD_REQUEST
        assert "this node serves" in unknown.value.message


def test_client_waits_for_a_new_shot_and_says_when_none_comes(
    ros, small_model_file, cylinder_features
):
    node = _predictor(ros, small_model_file)
    camera = Camera(ros)
    with ChainClient(ros.context, name="client_test", timeout=TIMEOUT_S) as client:
        assert client.wait_for_server(Service.PREDICT), "no /predict_push"
        camera.publish(cylinder_features, client.now() - 1.0)  # an older shot
        wait_until(lambda: node.features_received == 1, TIMEOUT_S, "the older shot")
        assert client.predict(PUSH).success

        # Answers about the older shot are asked again until the newer one is in.
        after = client.now()
        timer = threading.Timer(1.0, lambda: camera.publish(cylinder_features, client.now()))
        timer.start()
        try:
            start = time.monotonic()
            answer = client.predict(PUSH, after=after)
        finally:
            timer.join()
        assert answer.object_stamp >= after
        assert time.monotonic() - start >= 0.9, "answered about the older shot"

        # No shot after this moment comes: no answer, said so, within the timeout.
        start = time.monotonic()
        with pytest.raises(NoAnswerError):
            client.predict(PUSH, after=client.now() + 60.0, timeout=3.0)
        assert time.monotonic() - start < 2 * 3.0 + 1.0

    # A service nobody serves: NoAnswerError, not a hang.
    names = ChainNames(predict="/no_such_predict_push")
    with ChainClient(ros.context, name="client_test_alone", names=names, timeout=0.5) as alone:
        assert not alone.ready(Service.PREDICT)
        with pytest.raises(NoAnswerError, match="no_such_predict_push"):
            alone.predict(PUSH)


def test_client_resets_the_driver_and_executes_a_push(ros):
    overrides = [Parameter("odom_rate", value=20.0), Parameter("camera_rate", value=0.0),
                 Parameter("object_pose", value=[1.0, 0.0, 0.0])]  # fmt: skip
    ros.add(FakePioneerDriver(context=ros.context, parameter_overrides=overrides))
    # A lenient odometry watchdog: it is tested in test_push_executor, and a loaded
    # machine (every node spun by this process) can stall odometry for most of a second.
    lenient = [Parameter("odom_timeout", value=3.0)]
    ros.add(PushExecutor(context=ros.context, parameter_overrides=lenient))
    streams = (Stream.GROUND_TRUTH, Stream.ODOM)
    with ChainClient(ros.context, name="client_test", streams=streams,
                     timeout=TIMEOUT_S) as client:  # fmt: skip
        client.wait_for_servers((Service.RESET, Service.EXECUTE))
        object_pose = make_pose([1.0, 0.2, 0.0])
        reset = client.reset("", object_pose, make_pose([0.0, 0.2, 0.0]), friction=0.3, seed=2)
        truth = client.truth_after(reset.stamp)
        np.testing.assert_allclose(truth[:2], [1.0, 0.2], atol=1e-3)

        # The driver refuses overlapping poses: RefusedError with its reason.
        with pytest.raises(RefusedError, match="overlap"):
            client.reset("", object_pose, object_pose)
        # A start pose on the object: the action's START_FAILED.
        with pytest.raises(RefusedError) as start_failed:
            client.execute((0.1, 0.0), 1.0, start_pose=object_pose)
        assert start_failed.value.status == ExecutePush.Result.START_FAILED

        start = make_pose([0.66, 0.2, 0.0])
        push = client.execute((0.2, 0.0), 1.5, start_pose=start, settle_time=0.3)
        np.testing.assert_allclose(push.robot_start[:2], [0.66, 0.2], atol=1e-3)
        assert 0.03 < push.robot_end[0] - push.robot_start[0] < 0.35
        assert push.object_start is not None and push.object_end is not None
        assert push.object_end[0] - push.object_start[0] > 0.01, "pushed"
        assert 1.4 <= push.elapsed < 1.8
        # The client's own streams saw the same world.
        odom = client.wait_stamped(Stream.ODOM, reset.stamp)
        assert conv.pose_from_msg(odom.pose.pose)[0] > 0.66


def test_the_reset_stamp_divides_the_old_world_from_the_new(ros):
    """Every ground-truth message stamped at or after a reset's stamp shows the new world,
    every one stamped before it the old: a caller that waits for the stamp never gets an
    old-world pose, however late that message arrives."""
    from geometry_msgs.msg import PoseStamped

    overrides = [Parameter("odom_rate", value=50.0), Parameter("camera_rate", value=0.0)]
    ros.add(FakePioneerDriver(context=ros.context, parameter_overrides=overrides))
    seen: list[tuple[float, float]] = []  # (stamp, object x)
    lock = threading.Lock()

    def keep(msg: PoseStamped) -> None:
        with lock:
            seen.append((conv.time_from_msg(msg.header.stamp), msg.pose.position.x))

    listener = ros.add(rclpy.create_node("truth_listener", context=ros.context))
    with ChainClient(ros.context, name="client_stamp_test", streams=(Stream.GROUND_TRUTH,),
                     timeout=TIMEOUT_S) as client:  # fmt: skip
        listener.create_subscription(PoseStamped, client.names.of(Stream.GROUND_TRUTH), keep, 50)
        client.wait_for_servers((Service.RESET,))
        robot = make_pose([0.0, 0.0, 0.0])
        resets = []
        for x in (1.0, 1.3, 1.1):
            resets.append((client.reset("", make_pose([x, 0.0, 0.0]), robot, seed=1), x))
            assert client.truth_after(resets[-1][0].stamp)[0] == pytest.approx(x, abs=1e-3)
        time.sleep(0.3)  # late messages of the last world
    stamps = [r.stamp for r, _ in resets]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps), stamps
    with lock:
        got = list(seen)
    for (reset, x), end in zip(resets, [*stamps[1:], math.inf], strict=True):
        mine = [gx for stamp, gx in got if reset.stamp <= stamp < end]
        assert mine, f"no ground truth stamped in [{reset.stamp}, {end})"
        np.testing.assert_allclose(mine, x, atol=1e-3)
