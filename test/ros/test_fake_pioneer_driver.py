"""The fake Pioneer driver over real DDS: drive it, read odometry and clouds, reset it."""

from __future__ import annotations

import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import PoseStamped, Twist  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from pioneer_push_predictor_interfaces.srv import ResetWorld  # noqa: E402
from rclpy.duration import Duration  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import PointCloud2  # noqa: E402

from pioneer_push_predictor.ros.client import call, wait_until  # noqa: E402
from pioneer_push_predictor.ros.fake_pioneer_driver import FakePioneerDriver  # noqa: E402
from pioneer_push_predictor.ros.pointcloud2 import cloud_to_xyz  # noqa: E402
from pioneer_push_predictor.sim.objects import LIBRARY_DIR  # noqa: E402

TIMEOUT_S = 20.0


class Client:
    """A plain client written only from docs/interfaces.md: topics, QoS and the reset service."""

    def __init__(self, ros) -> None:
        self.node = ros.add(rclpy.create_node("driver_test_client", context=ros.context))
        self.odom: list[Odometry] = []
        self.clouds: list[PointCloud2] = []
        self.truth: list[PoseStamped] = []
        self.node.create_subscription(Odometry, "/odom", self.odom.append, 10)
        self.node.create_subscription(
            PointCloud2, "/camera/depth/points", self.clouds.append, qos_profile_sensor_data
        )
        self.node.create_subscription(PoseStamped, "/object/ground_truth", self.truth.append, 10)
        self.cmd = self.node.create_publisher(Twist, "/cmd_vel", 10)
        self.reset = self.node.create_client(ResetWorld, "/fake_pioneer/reset")

    def wait_for(self, predicate, timeout: float = TIMEOUT_S) -> None:
        wait_until(predicate, timeout, "the driver")

    def call_reset(self, **fields) -> ResetWorld.Response:
        assert self.reset.wait_for_service(timeout_sec=TIMEOUT_S)
        request = ResetWorld.Request(**{k: v for k, v in fields.items() if k != "poses"})
        (ox, oy), (rx, ry) = fields.get("poses", ((1.0, 0.0), (0.0, 0.0)))
        request.object_pose.position.x, request.object_pose.position.y = ox, oy
        request.object_pose.orientation.w = 1.0
        request.robot_pose.position.x, request.robot_pose.position.y = rx, ry
        request.robot_pose.orientation.w = 1.0
        return call(self.reset, request, TIMEOUT_S)


def _driver(ros, **params) -> FakePioneerDriver:
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return ros.add(FakePioneerDriver(context=ros.context, parameter_overrides=overrides))


def test_drive_then_silence_stops_the_robot(ros):
    _driver(ros, real_time_factor=4.0, camera_rate=0.0, odom_rate=20.0)
    client = Client(ros)
    client.wait_for(lambda: client.odom)
    reply = client.call_reset(object="training_cube", poses=((3.0, 0.0), (0.0, 0.0)), seed=3)
    assert reply.success, reply.message
    client.wait_for(lambda: client.clouds)  # a fresh shot after the reset
    cloud = client.clouds[-1]
    assert (cloud.height, cloud.width, cloud.point_step, cloud.is_dense) == (480, 640, 16, False)
    assert cloud.header.frame_id == "camera_depth_optical_frame"
    assert cloud_to_xyz(cloud).shape == (480, 640, 3)

    twist = Twist()
    twist.linear.x = 0.2
    # Keep commanding (10 Hz) until odometry shows the robot moving at speed, 0.3 m out.
    end = time.monotonic() + TIMEOUT_S
    while time.monotonic() < end:
        client.cmd.publish(twist)
        time.sleep(0.1)
        last = client.odom[-1]
        if last.pose.pose.position.x > 0.3 and abs(last.twist.twist.linear.x - 0.2) < 0.01:
            break
    moving = client.odom[-1]
    assert moving.header.frame_id == "odom" and moving.child_frame_id == "base_link"
    assert moving.pose.pose.position.x > 0.3
    assert moving.twist.twist.linear.x == pytest.approx(0.2, abs=0.02)
    # Silence: after the 0.6 s (simulated) timeout the base decelerates to a stop. A command
    # still in flight (a loaded machine delays delivery) is not silence: let it land first.
    client.cmd.wait_for_all_acked(Duration(seconds=TIMEOUT_S))
    time.sleep(1.0)
    client.wait_for(lambda: abs(client.odom[-1].twist.twist.linear.x) < 1e-3)
    stopped = client.odom[-1]
    x_then = stopped.pose.pose.position.x
    time.sleep(0.5)
    assert client.odom[-1].pose.pose.position.x == pytest.approx(x_then, abs=1e-4)


def test_reset_with_a_file_and_bad_requests(ros, tmp_path):
    _driver(ros, real_time_factor=0.0, publish_clock=True, camera_rate=0.0)
    client = Client(ros)
    client.wait_for(lambda: client.truth)
    path = tmp_path / "wedge.yaml"
    path.write_text("type: prism\npolygon: [[0, 0], [0.2, 0], [0, 0.2]]\nheight: 0.1\nmass: 0.3\n")
    reply = client.call_reset(object=str(path), poses=((1.2, 0.3), (0.0, 0.0)), friction=0.3)
    assert reply.success, reply.message
    client.wait_for(lambda: client.truth and abs(client.truth[-1].pose.position.y - 0.3) < 1e-6)
    assert client.truth[-1].pose.position.z == pytest.approx(0.05, abs=2e-3)  # set on ground
    n_truth = len(client.truth)

    bad = client.call_reset(object="no_such_object")
    assert not bad.success and "unknown object" in bad.message
    nan = client.call_reset(object="training_cube", poses=((float("nan"), 0.0), (0.0, 0.0)))
    assert not nan.success and "non-finite" in nan.message
    overlap = client.call_reset(object="training_cube", poses=((0.2, 0.0), (0.0, 0.0)))
    assert not overlap.success and "overlap" in overlap.message
    broken = tmp_path / "broken.yaml"
    broken.write_text("type: box\nsize: [0.1, 0.1]\nmass: 1\n")
    reply = client.call_reset(object=str(broken))
    assert not reply.success and "broken.yaml" in reply.message
    # The world is unchanged: the wedge is still where it was put.
    client.wait_for(lambda: len(client.truth) > n_truth + 2)
    assert client.truth[-1].pose.position.y == pytest.approx(0.3, abs=1e-6)
    # With publish_clock, stamps are simulated time, and it runs faster than real time.
    assert client.truth[-1].header.stamp.sec + client.truth[-1].header.stamp.nanosec > 0


def test_library_file_path_is_accepted(ros):
    _driver(ros, real_time_factor=0.0, camera_rate=0.0)
    client = Client(ros)
    reply = client.call_reset(object=str(LIBRARY_DIR / "cylinder.yaml"), seed=1)
    assert reply.success, reply.message
    assert "friction" in reply.message
    assert np.isfinite(float(reply.message.rsplit(" ", 1)[-1]))
