"""``pointcloud_node``: depth cloud + odometry → ``/surface_features`` (docs/interfaces.md).

Subscribes ``/camera/depth/points`` (sensor-data QoS keeping only the newest cloud: a
busy node works on the latest shot) and ``/odom``; looks up the robot
pose at the cloud's stamp in a small odometry buffer (``tf2`` is not on PyPI), applies the
camera mounting (parameter ``camera_mount``), extracts the object's surface features
(:func:`pioneer_push_predictor.features.extract_features`) and publishes them in ``odom``,
stamped as the source cloud (reliable, transient-local depth 1 for late joiners).

It never dies on input: a cloud that cannot be read or gives no features is logged
(throttled) with the reason, counted, and nothing is published for it.
"""

from __future__ import annotations

import threading
from dataclasses import fields
from typing import Any

import numpy as np
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from sensor_msgs.msg import PointCloud2

from pioneer_push_predictor.camera import DEFAULT_MOUNT_XYZRPY, CameraMount
from pioneer_push_predictor.features import FeatureParams, FeaturesError, extract_features
from pioneer_push_predictor.geometry import GeometryError, compose
from pioneer_push_predictor.ros.odom_buffer import OdomBuffer, OdomLookupError
from pioneer_push_predictor.ros.pointcloud2 import (
    CloudLayoutError,
    cloud_to_xyz,
    features_to_cloud,
)
from pioneer_push_predictor.ros.spin import spin_node

#: Seconds between two log lines about rejected input of one kind.
LOG_THROTTLE_S = 2.0
#: Sensor-data QoS (best effort, volatile), but only the newest cloud waits: a node that
#: takes longer per cloud than the camera's period (a busy machine) works on the latest shot
#: instead of a queue of old ones (with depth 5 the features came 10 s late under load).
NEWEST_CLOUD_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=qos_profile_sensor_data.reliability,
    durability=qos_profile_sensor_data.durability,
)
FEATURES_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
_FEATURE_PARAM_PREFIX = "features."


def _stamp_seconds(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def _pose_of_odometry(msg: Odometry) -> np.ndarray:
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    return np.array([p.x, p.y, p.z, q.x, q.y, q.z, q.w])


class PointCloudNode(Node):
    """Turns each depth shot into the object's surface features."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("pointcloud_node", **kwargs)
        self._declare_parameters()
        self.add_on_set_parameters_callback(self._validate_parameters)
        self._mount = CameraMount(tuple(self.get_parameter("camera_mount").value))
        self._params = self._feature_params()
        self._odom_frame = self.get_parameter("odom_frame").value
        self._camera_frame = self.get_parameter("camera_frame").value
        self._odom_wait = self.get_parameter("odom_wait").value
        self._rng = np.random.default_rng(self.get_parameter("seed").value)
        self._odom = OdomBuffer(tolerance=self.get_parameter("odom_tolerance").value)
        #: Counters and the last rejection reason (for diagnostics and tests).
        self.published = 0
        self.rejected = 0
        self.last_rejection = ""
        self._stats_lock = threading.Lock()

        self._publisher = self.create_publisher(PointCloud2, "surface_features", FEATURES_QOS)
        self._odom_sub = self.create_subscription(
            Odometry, "odom", self._on_odom, 50,
            callback_group=MutuallyExclusiveCallbackGroup(),
        )  # fmt: skip
        self._cloud_sub = self.create_subscription(
            PointCloud2, "camera/depth/points", self._on_cloud, NEWEST_CLOUD_QOS,
            callback_group=MutuallyExclusiveCallbackGroup(),
        )  # fmt: skip

    # ------------------------------------------------------------------ parameters

    def _declare_parameters(self) -> None:
        self.declare_parameter(
            "camera_mount",
            [float(v) for v in DEFAULT_MOUNT_XYZRPY],
            ParameterDescriptor(
                description="camera body pose in base_link: [x, y, z, roll, pitch, yaw] (m, rad)"
            ),
        )
        self.declare_parameter("odom_frame", "odom", ParameterDescriptor(
            description="frame of /surface_features (the odometry's frame)"))  # fmt: skip
        self.declare_parameter("camera_frame", "camera_depth_optical_frame", ParameterDescriptor(
            description="expected frame_id of the clouds; empty accepts any"))  # fmt: skip
        self.declare_parameter("odom_tolerance", 0.15, ParameterDescriptor(
            description="seconds a cloud may lie outside the buffered odometry (s)",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=10.0)]))  # fmt: skip
        self.declare_parameter("odom_wait", 0.5, ParameterDescriptor(
            description="seconds to wait for odometry to catch up with a cloud's stamp",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=10.0)]))  # fmt: skip
        self.declare_parameter("seed", 0, ParameterDescriptor(
            description="seed of RANSAC and feature subsampling",
            integer_range=[IntegerRange(from_value=0, to_value=2**31 - 1)]))  # fmt: skip
        defaults = FeatureParams()
        for f in fields(FeatureParams):
            value = getattr(defaults, f.name)
            value = value.value if hasattr(value, "value") else value
            self.declare_parameter(
                _FEATURE_PARAM_PREFIX + f.name, value,
                ParameterDescriptor(description=f"FeatureParams.{f.name} (see features.params)"),
            )  # fmt: skip

    def _feature_params(self, overrides: dict[str, Any] | None = None) -> FeatureParams:
        values = {}
        for f in fields(FeatureParams):
            values[f.name] = self.get_parameter(_FEATURE_PARAM_PREFIX + f.name).value
        values.update(overrides or {})
        return FeatureParams(**values)

    def _validate_parameters(self, params: list) -> SetParametersResult:
        overrides = {}
        mount = None
        for p in params:
            if p.name == "camera_mount":
                if p.type_ != Parameter.Type.DOUBLE_ARRAY or len(p.value) != 6:
                    return SetParametersResult(
                        successful=False, reason="camera_mount needs 6 doubles"
                    )
                if not np.isfinite(p.value).all():
                    return SetParametersResult(
                        successful=False, reason="camera_mount must be finite"
                    )
                x, y, z, roll, pitch, yaw = (float(v) for v in p.value)
                mount = CameraMount((x, y, z, roll, pitch, yaw))
            elif p.name.startswith(_FEATURE_PARAM_PREFIX):
                overrides[p.name[len(_FEATURE_PARAM_PREFIX) :]] = p.value
        new_params = None
        if overrides:
            try:
                new_params = self._feature_params(overrides)
            except (FeaturesError, TypeError) as err:
                return SetParametersResult(successful=False, reason=str(err))
        # Accepted: the next cloud uses the new values (until __init__ has read them all,
        # the initial values are applied there instead).
        if mount is not None and hasattr(self, "_mount"):
            self._mount = mount
        if new_params is not None and hasattr(self, "_params"):
            self._params = new_params
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ callbacks

    def _on_odom(self, msg: Odometry) -> None:
        try:
            self._odom.add(_stamp_seconds(msg.header.stamp), _pose_of_odometry(msg))
        except (ValueError, GeometryError) as err:
            self._reject(f"odometry ignored: {err}", kind="odom")

    def _on_cloud(self, msg: PointCloud2) -> None:
        try:
            self._process(msg)
        except CloudLayoutError as err:
            self._reject(f"cloud ignored, bad layout: {err}", kind="layout")
        except OdomLookupError as err:
            self._reject(f"cloud ignored: {err}", kind="odom")
        except FeaturesError as err:
            self._reject(f"cloud ignored, no features: {err}", kind="features")
        except Exception as err:  # the node must survive any input
            self._reject(f"cloud ignored, unexpected {type(err).__name__}: {err}", kind="bug")

    def _process(self, msg: PointCloud2) -> None:
        if self._camera_frame and msg.header.frame_id != self._camera_frame:
            reason = (
                f"cloud is in frame {msg.header.frame_id!r}, expected {self._camera_frame!r} "
                "(parameter camera_frame; empty accepts any)"
            )
            raise CloudLayoutError(reason)
        points = cloud_to_xyz(msg)
        stamp = _stamp_seconds(msg.header.stamp)
        self._odom.wait_for(stamp, self._odom_wait)
        robot = self._odom.lookup(stamp)
        camera = compose(robot, self._mount.base_T_optical)
        features = extract_features(points, camera, self._params, self._rng, stamp=stamp)
        self._publisher.publish(features_to_cloud(features, self._odom_frame, msg.header.stamp))
        with self._stats_lock:
            self.published += 1
        self.get_logger().debug(f"published {len(features)} features at t = {stamp:.3f}")

    def _reject(self, reason: str, kind: str) -> None:
        with self._stats_lock:
            self.rejected += 1
            self.last_rejection = reason
        # One call site per kind, so that a flood of one kind does not hide another.
        logger = self.get_logger()
        if kind == "layout":
            logger.warning(reason, throttle_duration_sec=LOG_THROTTLE_S)
        elif kind == "odom":
            logger.warning(reason, throttle_duration_sec=LOG_THROTTLE_S)
        elif kind == "features":
            logger.warning(reason, throttle_duration_sec=LOG_THROTTLE_S)
        else:
            logger.error(reason, throttle_duration_sec=LOG_THROTTLE_S)


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run pioneer_push_predictor pointcloud_node``."""
    spin_node(PointCloudNode, args, threads=2)
