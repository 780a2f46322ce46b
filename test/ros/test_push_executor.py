"""``push_executor`` over real DDS with the fake driver: execute, start pose, refusals,
cancel, and the odometry watchdog."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import Twist  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from pioneer_push_predictor_interfaces.action import ExecutePush  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from pioneer_push_predictor.geometry import make_pose  # noqa: E402
from pioneer_push_predictor.ros import conversions as conv  # noqa: E402
from pioneer_push_predictor.ros.client import wait_future  # noqa: E402
from pioneer_push_predictor.ros.fake_pioneer_driver import FakePioneerDriver  # noqa: E402
from pioneer_push_predictor.ros.push_executor import PushExecutor  # noqa: E402

TIMEOUT_S = 30.0
R = ExecutePush.Result
# The odometry watchdog where it is not under test: generous, so that a loaded machine
# (a test process spinning every node, 20 Hz odometry) does not trip it.
LENIENT_WATCHDOG_S = 3.0


def _executor(ros, **params) -> PushExecutor:
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(PushExecutor(context=ros.context, parameter_overrides=overrides))


def _driver(ros) -> FakePioneerDriver:
    overrides = [Parameter("odom_rate", value=20.0), Parameter("camera_rate", value=0.0),
                 Parameter("object_pose", value=[1.0, 0.0, 0.0])]  # fmt: skip
    return ros.add(FakePioneerDriver(context=ros.context, parameter_overrides=overrides))


class Client:
    def __init__(self, ros) -> None:
        self.node = ros.add(rclpy.create_node("executor_test_client", context=ros.context))
        self.action = ActionClient(self.node, ExecutePush, "execute_push")
        self.commands: list[Twist] = []
        self.node.create_subscription(Twist, "cmd_vel", self.commands.append, 10)
        assert self.action.wait_for_server(timeout_sec=TIMEOUT_S), "no execute_push"

    def send(self, vx=0.1, wz=0.0, duration=1.0, start=None, settle=0.0, feedback=None):
        goal = ExecutePush.Goal(duration=duration, settle_time=settle)
        goal.twist.linear.x, goal.twist.angular.z = vx, wz
        if start is not None:
            goal.use_start_pose = True
            goal.start_pose = conv.pose_to_msg(start)
        future = self.action.send_goal_async(goal, feedback_callback=feedback)
        return _wait(future)

    def result(self, handle) -> ExecutePush.Result:
        assert handle.accepted
        return _wait(handle.get_result_async()).result


def _play_odometry(node, topic: str, stop: threading.Event, seconds: float = float("inf")):
    """A started thread publishing still odometry on ``topic`` at 20 Hz until ``stop`` is
    set or ``seconds`` have passed."""
    publisher = node.create_publisher(Odometry, topic, 10)

    def play() -> None:
        msg = Odometry()
        msg.header.frame_id = "odom"
        msg.pose.pose.orientation.w = 1.0
        end = time.monotonic() + seconds
        while not stop.is_set() and time.monotonic() < end:
            publisher.publish(msg)
            time.sleep(0.05)

    player = threading.Thread(target=play)
    player.start()
    return player


def _wait(future, timeout: float = TIMEOUT_S):
    return wait_future(future, timeout, "execute_push over DDS")


def test_push_from_a_start_pose_reports_robot_and_object(ros):
    _driver(ros)
    _executor(ros, odom_timeout=LENIENT_WATCHDOG_S)
    client = Client(ros)
    feedback = []
    start = make_pose([0.66, 0.0, 0.0])  # the cube's face is at 0.9 m, the bumper's at +0.23
    handle = client.send(vx=0.2, duration=1.5, start=start, settle=0.3,
                         feedback=lambda msg: feedback.append(msg.feedback))  # fmt: skip
    result = client.result(handle)
    assert result.status == R.OK and result.success, result.message
    robot_start = conv.pose_from_msg(result.robot_start_pose.pose)
    robot_end = conv.pose_from_msg(result.robot_pose.pose)
    np.testing.assert_allclose(robot_start[:2], [0.66, 0.0], atol=1e-3)
    # 0.2 m/s for 1.5 s, less on a loaded machine (the driver then lags real time)
    assert 0.03 < robot_end[0] - robot_start[0] < 0.35
    assert result.object_pose_known
    moved = conv.pose_from_msg(result.object_pose.pose)[0]
    assert moved - conv.pose_from_msg(result.object_start_pose.pose)[0] > 0.01, "pushed"
    assert 1.4 <= result.elapsed < 1.8
    # 20 Hz commands with feedback, then a stop.
    assert 20 <= len(feedback) <= 35, len(feedback)
    assert feedback[-1].odom.header.frame_id == "odom"
    assert client.commands[-1].linear.x == 0.0


def test_bad_goals_and_cancel_stop_the_robot(ros):
    _driver(ros)
    _executor(ros, odom_timeout=LENIENT_WATCHDOG_S)
    client = Client(ros)
    for fields, reason in (
        ({"vx": float("nan")}, "non-finite"),
        ({"vx": 5.0}, "exceeds"),
        ({"duration": 0.0}, "duration 0"),
        ({"settle": -1.0}, "settle_time"),
    ):
        result = client.result(client.send(**fields))
        assert result.status == R.BAD_GOAL and reason in result.message, result.message
    # A start pose inside the object: the driver refuses it.
    inside = client.result(client.send(start=make_pose([1.0, 0.0, 0.0])))  # on the cube
    assert inside.status == R.START_FAILED and "overlap" in inside.message
    # Cancel a long push: canceled and stopped.
    handle = client.send(vx=0.1, duration=20.0)
    time.sleep(0.5)
    _wait(handle.cancel_goal_async())
    result = client.result(handle)
    assert result.status == R.CANCELED, result.message
    time.sleep(0.2)
    assert client.commands[-1].linear.x == 0.0


def test_watchdog_stops_the_robot_when_odom_goes_silent(ros):
    # No driver: the test plays odometry itself on a topic of its own, then stops.
    _executor(ros, odom_topic="test_odom", reset_service="")
    client = Client(ros)
    silent = client.result(client.send(duration=1.0))
    assert silent.status == R.ODOM_SILENT, silent.message
    stop = threading.Event()
    player = _play_odometry(client.node, "test_odom", stop, seconds=1.0)
    time.sleep(0.3)
    handle = client.send(duration=5.0)
    try:
        result = client.result(handle)
    finally:
        stop.set()
        player.join()
    assert result.status == R.ODOM_SILENT and "robot stopped" in result.message, result.message
    assert 0.3 < result.elapsed < 2.5
    time.sleep(0.2)
    assert client.commands[-1].linear.x == 0.0
    # Without a reset service the start pose is only checked: the robot is not there.
    far = client.result(client.send(start=make_pose([5.0, 0.0, 0.0])))
    assert far.status in (R.START_FAILED, R.ODOM_SILENT), far.message


def test_a_push_with_nobody_on_cmd_vel_is_refused_not_driven_blind(ros, monkeypatch):
    # Odometry comes, but nothing subscribes to the executor's cmd_vel: commands would be lost.
    import pioneer_push_predictor.ros.push_executor as executor_module

    monkeypatch.setattr(executor_module, "RESET_TIMEOUT_S", 1.0)
    _executor(ros, odom_topic="lonely_odom", cmd_vel_topic="nobody_listens", reset_service="",
              odom_timeout=LENIENT_WATCHDOG_S)  # fmt: skip
    client = Client(ros)
    stop = threading.Event()
    player = _play_odometry(client.node, "lonely_odom", stop)
    try:
        time.sleep(0.3)
        result = client.result(client.send(duration=1.0))
    finally:
        stop.set()
        player.join()
    assert result.status == R.FAILED and not result.success, result.message
    assert "nothing subscribes to nobody_listens" in result.message
    assert result.elapsed == 0.0  # never drove
