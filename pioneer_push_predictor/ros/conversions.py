"""Message ↔ core converters at the ROS edge: poses, twists, odometry, time, xyz clouds.

Core poses are ``(7,)`` arrays ``[x, y, z, qx, qy, qz, qw]`` (the same order as ROS).
"""

from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseStamped, Twist
from nav_msgs.msg import Odometry

from pioneer_push_predictor.geometry.se3 import FloatArray

#: The Kinect/depth_image_proc layout: x, y, z float32 at 0/4/8, 16-byte points.
XYZ_POINT_STEP = 16
_XYZ_DTYPE = np.dtype(
    {"names": ["x", "y", "z"], "formats": ["<f4"] * 3, "offsets": [0, 4, 8], "itemsize": 16}
)


def time_to_msg(seconds: float) -> Time:
    sec = math.floor(seconds)
    return Time(sec=int(sec), nanosec=min(round((seconds - sec) * 1e9), 999_999_999))


def time_from_msg(stamp: Time) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def pose_to_msg(pose: FloatArray) -> Pose:
    p = [float(v) for v in pose]
    msg = Pose()
    msg.position.x, msg.position.y, msg.position.z = p[0], p[1], p[2]
    msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w = p[3:7]
    return msg


def pose_from_msg(msg: Pose) -> FloatArray:
    """``(7,)`` pose; the quaternion is returned as given (callers check/normalise it)."""
    o, p = msg.orientation, msg.position
    return np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w])


def pose_stamped_to_msg(pose: FloatArray, frame_id: str, stamp: Time) -> PoseStamped:
    msg = PoseStamped(pose=pose_to_msg(pose))
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    return msg


def twist_from_msg(msg: Twist) -> FloatArray:
    """``(2,)`` ``(vx, wz)``: the planar base's part of a twist (others are ignored)."""
    return np.array([msg.linear.x, msg.angular.z])


def odometry_to_msg(
    pose: FloatArray, twist: FloatArray, frame_id: str, child_frame_id: str, stamp: Time
) -> Odometry:
    """Odometry of ``child_frame_id`` in ``frame_id``; ``twist`` ``(vx, wz)`` in the child."""
    msg = Odometry()
    msg.header.frame_id = frame_id
    msg.header.stamp = stamp
    msg.child_frame_id = child_frame_id
    msg.pose.pose = pose_to_msg(pose)
    msg.twist.twist.linear.x = float(twist[0])
    msg.twist.twist.angular.z = float(twist[1])
    return msg
