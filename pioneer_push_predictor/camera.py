"""The depth camera: Kinect-like intrinsics, noise and its mounting on the robot (pure core).

Shared by the simulated camera (which casts rays with these numbers) and the point-cloud
node (which puts clouds into ``odom`` with the mounting). Frames:

- ``camera_depth_optical_frame`` (REP 103 optical): z forward along the optical axis,
  x right, y down. Points of the cloud are in this frame.
- ``base_T_camera``: pose of the optical frame in ``base_link`` (:class:`CameraMount`),
  configuration shared through ``config/*.yaml`` (key ``camera_mount``: ``[x, y, z, roll,
  pitch, yaw]``, the camera body's pose, x forward; the optical rotation is added here).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from pioneer_push_predictor.geometry import compose, make_pose
from pioneer_push_predictor.geometry.se3 import FloatArray

#: Camera body (x forward, z up) → optical frame (z forward, x right, y down).
BODY_T_OPTICAL: FloatArray = make_pose([0.0, 0.0, 0.0], [-0.5, 0.5, -0.5, 0.5])


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole model of the ROS openni depth camera, pixels and metres (defaults: its
    intrinsics fx = fy = 575.8, cx = 314.5, cy = 235.5)."""

    width: int = 640
    height: int = 480
    fx: float = 575.8
    fy: float = 575.8
    cx: float = 314.5
    cy: float = 235.5
    #: Returns nearer or farther than these are NaN (Kinect ≈ 0.5–4.5 m).
    min_range: float = 0.5
    max_range: float = 4.5

    def ray_directions(self) -> FloatArray:
        """``(height, width, 3)`` directions ``((u−cx)/fx, (v−cy)/fy, 1)`` in the optical frame.

        Scaled so that the distance along one is the point's z-depth.
        """
        u, v = np.meshgrid(np.arange(self.width), np.arange(self.height))
        return np.stack(
            [(u - self.cx) / self.fx, (v - self.cy) / self.fy, np.ones(u.shape)], axis=-1
        )


@dataclass(frozen=True)
class DepthNoise:
    """Axial noise σ_z = a + b (z − z0)² (Nguyen, Izadi & Lovell 2012), metres."""

    a: float = 0.0012
    b: float = 0.0019
    z0: float = 0.4
    #: Multiplies σ_z; 0 turns noise off, > 1 mimics a worse (real) sensor.
    scale: float = 1.0
    #: Disparity quantisation (structured-light sensors): depth comes from a disparity
    #: ``f·b / z`` rounded to steps of this many pixels (Kinect v1: 1/8 px); 0 = off.
    disparity_step: float = 0.0
    #: Projector–camera baseline b (m) and focal length f (px) of that disparity.
    baseline: float = 0.075
    focal: float = 575.8

    def sigma(self, z: FloatArray) -> FloatArray:
        return self.scale * (self.a + self.b * (np.asarray(z) - self.z0) ** 2)

    def quantize(self, z: FloatArray) -> FloatArray:
        """Depths ``z`` (m, > 0) as the sensor reports them: disparity rounded to
        ``disparity_step`` px (unchanged when the step is 0). The depth step grows as
        ``z² · step / (f·b)``: ≈ 4 mm at 1.3 m for a Kinect v1."""
        z = np.asarray(z, dtype=np.float64)
        if self.disparity_step <= 0.0:
            return z
        fb = self.focal * self.baseline
        disparity = np.maximum(np.round(fb / z / self.disparity_step), 1.0) * self.disparity_step
        return fb / disparity


#: Default mounting: camera body 0.10 m behind the rotation centre, 0.85 m up, pitched
#: 35° down, so that an object 0.6–1.5 m ahead is in view and beyond the minimum range.
DEFAULT_MOUNT_XYZRPY = (-0.10, 0.0, 0.85, 0.0, np.deg2rad(35.0), 0.0)


@dataclass(frozen=True)
class CameraMount:
    """Where the camera sits on the robot: camera body pose in ``base_link`` (m, rad)."""

    xyz_rpy: tuple[float, float, float, float, float, float] = DEFAULT_MOUNT_XYZRPY
    intrinsics: CameraIntrinsics = field(default_factory=CameraIntrinsics)

    @property
    def base_T_optical(self) -> FloatArray:
        """``(7,)`` pose of ``camera_depth_optical_frame`` in ``base_link``."""
        x, y, z, roll, pitch, yaw = self.xyz_rpy
        q = Rotation.from_euler("xyz", [roll, pitch, yaw]).as_quat()
        return compose(make_pose([x, y, z], q), BODY_T_OPTICAL)
