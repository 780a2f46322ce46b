"""``pointcloud_node`` over real DDS: synthetic Kinect cloud + ``/odom`` in,
``/surface_features`` out, checked for accuracy on what came over the wire; malformed
input is rejected with a reason and the node keeps answering."""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from builtin_interfaces.msg import Time  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from sensor_msgs.msg import PointCloud2, PointField  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "features"))
from feature_checks import check_box, check_cylinder  # noqa: E402

from pioneer_push_predictor.features import FeatureParams, SurfaceFeatures  # noqa: E402
from pioneer_push_predictor.features.synthetic import (  # noqa: E402
    Box,
    Cylinder,
    Scene,
    SyntheticKinect,
)
from pioneer_push_predictor.geometry import compose, pose_from_se2, transform_points  # noqa: E402
from pioneer_push_predictor.ros.pointcloud2 import cloud_to_features, xyz_to_cloud  # noqa: E402
from pioneer_push_predictor.ros.pointcloud_node import FEATURES_QOS, PointCloudNode  # noqa: E402

TIMEOUT_S = 15.0
CAMERA_FRAME = "camera_depth_optical_frame"
ROBOT = pose_from_se2([0.5, -0.3, 0.4])
KINECT = SyntheticKinect()


class Harness:
    """Publishes clouds and odometry, collects ``/surface_features`` by stamp."""

    def __init__(self, ros) -> None:
        self.node = ros.add(PointCloudNode(
            context=ros.context,
            parameter_overrides=[Parameter("odom_wait", value=0.3)],
        ))  # fmt: skip
        self.io = ros.add(rclpy.create_node("test_io", context=ros.context))
        self.cloud_pub = self.io.create_publisher(
            PointCloud2, "camera/depth/points", qos_profile_sensor_data
        )
        self.odom_pub = self.io.create_publisher(Odometry, "odom", 50)
        self.received: dict[tuple[int, int], PointCloud2] = {}
        self._cond = threading.Condition()
        self.io.create_subscription(PointCloud2, "surface_features", self._on_features,
                                    FEATURES_QOS)  # fmt: skip
        deadline = time.monotonic() + TIMEOUT_S
        while time.monotonic() < deadline:
            if (self.cloud_pub.get_subscription_count() and self.odom_pub.get_subscription_count()
                    and self.io.count_publishers("surface_features")):  # fmt: skip
                break
            time.sleep(0.05)
        else:
            pytest.fail("pointcloud_node never matched the test's publishers")

    def _on_features(self, msg: PointCloud2) -> None:
        with self._cond:
            self.received[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = msg
            self._cond.notify_all()

    def publish_odom(self, sec: int, robot: np.ndarray) -> None:
        for dt_ns in (-200_000_000, -100_000_000, 0, 100_000_000):
            total = sec * 1_000_000_000 + dt_ns
            msg = Odometry()
            msg.header.stamp = Time(sec=total // 1_000_000_000, nanosec=total % 1_000_000_000)
            msg.header.frame_id = "odom"
            msg.child_frame_id = "base_link"
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            p.x, p.y, p.z = (float(v) for v in robot[:3])
            q.x, q.y, q.z, q.w = (float(v) for v in robot[3:])
            self.odom_pub.publish(msg)

    def features_for(self, cloud: PointCloud2, attempts: int = 3) -> PointCloud2:
        key = (cloud.header.stamp.sec, cloud.header.stamp.nanosec)
        for _ in range(attempts):  # best effort: a 4.9 MB cloud may be dropped; resend
            self.cloud_pub.publish(cloud)
            with self._cond:
                if self._cond.wait_for(lambda: key in self.received, TIMEOUT_S / attempts):
                    return self.received[key]
        pytest.fail(f"no /surface_features for stamp {key}; last rejection: "
                    f"{self.node.last_rejection!r}")  # fmt: skip

    def expect_rejection(self, cloud: PointCloud2, match: str) -> None:
        before = self.node.rejected
        published = self.node.published
        deadline = time.monotonic() + TIMEOUT_S
        while self.node.rejected == before and time.monotonic() < deadline:
            self.cloud_pub.publish(cloud)
            time.sleep(0.1 if cloud.width * cloud.height < 1000 else 1.0)
        assert self.node.rejected > before, f"cloud was never rejected (wanted {match!r})"
        assert match in self.node.last_rejection, self.node.last_rejection
        assert self.node.published == published
        key = (cloud.header.stamp.sec, cloud.header.stamp.nanosec)
        assert key not in self.received


def _shot(scene: Scene, sec: int, seed: int) -> PointCloud2:
    points = KINECT.render(scene, ROBOT, rng=seed)
    return xyz_to_cloud(points, CAMERA_FRAME, Time(sec=sec))


def _decoded(msg: PointCloud2) -> SurfaceFeatures:
    assert msg.header.frame_id == "odom"
    poses, curvatures = cloud_to_features(msg)
    return SurfaceFeatures(poses, curvatures, poses[0], poses[:, :3])


def _ahead(x: float, y: float) -> tuple[float, float]:
    """A point ``(x, y)`` in the robot's base frame, in ``odom``."""
    p = transform_points(ROBOT, np.array([x, y, 0.0]))
    return float(p[0]), float(p[1])


@pytest.fixture
def harness(ros) -> Harness:
    return Harness(ros)


def test_cylinder_and_cube_over_dds(harness):
    params = FeatureParams()
    cyl = Cylinder(radius=0.1, height=0.2, xy=_ahead(1.0, 0.0))
    harness.publish_odom(100, ROBOT)
    msg = harness.features_for(_shot(Scene((cyl,)), 100, seed=1))
    features = _decoded(msg)
    assert len(features) == params.num_features
    check_cylinder(features, cyl, params)

    cube = Box(size=(0.2, 0.2, 0.2), xy=_ahead(1.1, 0.1), yaw=0.9)
    harness.publish_odom(101, ROBOT)
    msg = harness.features_for(_shot(Scene((cube,)), 101, seed=2))
    check_box(_decoded(msg), cube, params)


def _small_cloud(sec: int) -> PointCloud2:
    pts = np.zeros((4, 5, 3), np.float32)
    return xyz_to_cloud(pts, CAMERA_FRAME, Time(sec=sec))


def _mutated(sec: int, **kwargs) -> PointCloud2:
    msg = _small_cloud(sec)
    for k, v in kwargs.items():
        setattr(msg, k, v)
    return msg


def _fields(msg: PointCloud2, **kwargs) -> PointCloud2:
    for f in msg.fields:
        for k, v in kwargs.items():
            setattr(f, k, v)
    return msg


def test_malformed_input_is_rejected_and_the_node_lives_on(harness):
    harness.publish_odom(200, ROBOT)
    cases = [
        (_mutated(200, data=bytes(50)), "expected row_step"),
        (_mutated(200, point_step=8), "does not fit in point_step 8"),
        (_mutated(200, point_step=20), "row_step 80 < point_step 20"),
        (_mutated(200, fields=_small_cloud(0).fields[:2]), "no field(s) z"),
        (_fields(_small_cloud(200), datatype=PointField.FLOAT64), "need float32"),
        # Big-endian clouds are decoded (test_pointcloud2.py); these little-endian bytes read
        # as big-endian hold no point at a plausible depth.
        (_mutated(200, is_bigendian=True), "no valid point"),
        (_mutated(200, width=0, row_step=0, data=b""), "empty"),
        (
            _mutated(200, header=Header(frame_id="base_link", stamp=Time(sec=200))),
            "expected 'camera_depth_optical_frame'",
        ),
        (
            xyz_to_cloud(np.full((480, 640, 3), np.nan, np.float32), CAMERA_FRAME, Time(sec=200)),
            "no valid point",
        ),
        (_shot(Scene(()), 200, seed=3), "no object"),
        (_shot(Scene((Cylinder(xy=_ahead(1.0, 0.0)),)), 900, seed=4), "no odometry at t"),
    ]
    for cloud, match in cases:
        harness.expect_rejection(cloud, match)
    cyl = Cylinder(xy=_ahead(0.9, -0.1))
    harness.publish_odom(201, ROBOT)
    check_cylinder(_decoded(harness.features_for(_shot(Scene((cyl,)), 201, seed=5))), cyl,
                   FeatureParams())  # fmt: skip


def test_camera_mount_parameter_is_validated(harness):
    result = harness.node.set_parameters([Parameter("camera_mount", value=[0.0, 1.0])])
    assert not result[0].successful and "6 doubles" in result[0].reason
    result = harness.node.set_parameters([Parameter("features.voxel_size", value=-1.0)])
    assert not result[0].successful and "voxel_size" in result[0].reason
    mount = [-0.1, 0.0, 0.85, 0.0, 0.6, 0.0]
    assert harness.node.set_parameters([Parameter("camera_mount", value=mount)])[0].successful
    np.testing.assert_allclose(harness.node._mount.xyz_rpy, mount)
    assert compose(ROBOT, harness.node._mount.base_T_optical).shape == (7,)
