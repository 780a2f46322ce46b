"""The fake driver with ``cmd_vel_stamped``: Jazzy's navigation stack sends
``geometry_msgs/TwistStamped`` on ``cmd_vel``; the driver drives on them as on Twist."""

from __future__ import annotations

import time

import pytest

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import TwistStamped  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from pioneer_push_predictor.ros.fake_pioneer_driver import FakePioneerDriver  # noqa: E402

TIMEOUT_S = 20.0


def _wait(predicate, what: str) -> None:
    end = time.monotonic() + TIMEOUT_S
    while not predicate():
        assert time.monotonic() < end, f"timed out waiting for {what}"
        time.sleep(0.02)


def test_driver_drives_on_twist_stamped(ros):
    overrides = [
        Parameter("cmd_vel_stamped", value=True),
        Parameter("odom_topic", value="pose"),  # as p2os-derived drivers
        Parameter("camera_rate", value=0.0),
        Parameter("real_time_factor", value=2.0),
        Parameter("object_pose", value=[3.0, 0.0, 0.0]),
    ]
    ros.add(FakePioneerDriver(context=ros.context, parameter_overrides=overrides))
    node = ros.add(rclpy.create_node("stamped_client", context=ros.context))
    odom: list[Odometry] = []
    node.create_subscription(Odometry, "/pose", odom.append, 10)
    cmd = node.create_publisher(TwistStamped, "/cmd_vel", 10)
    _wait(lambda: odom and cmd.get_subscription_count() > 0, "the driver")
    x0 = odom[-1].pose.pose.position.x
    msg = TwistStamped()
    msg.header.frame_id = "base_link"
    msg.twist.linear.x = 0.2
    deadline = time.monotonic() + 1.0
    while time.monotonic() < deadline:
        msg.header.stamp = node.get_clock().now().to_msg()
        cmd.publish(msg)
        time.sleep(0.05)
    _wait(lambda: odom[-1].pose.pose.position.x - x0 > 0.05, "the robot to move")
    assert abs(odom[-1].pose.pose.position.y) < 0.01
