"""A synthetic Kinect for tests and benchmarks: exact ray casting of analytic shapes.

The scene is the ground plane ``z = 0`` of ``odom`` plus upright analytic shapes (box,
cylinder, sphere). Rays leave the optical centre through every pixel of
:class:`~pioneer_push_predictor.camera.CameraIntrinsics`; the first hit is perturbed along
the ray by the axial noise of :class:`~pioneer_push_predictor.camera.DepthNoise`, and
misses or depths outside ``[min_range, max_range]`` are NaN — the organized cloud a Kinect
driver publishes, in ``camera_depth_optical_frame``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pioneer_push_predictor.camera import CameraMount, DepthNoise
from pioneer_push_predictor.features.errors import FeaturesError
from pioneer_push_predictor.geometry import (
    IDENTITY_POSE,
    compose,
    inverse,
    make_pose,
    quat_from_yaw,
    quat_rotate,
    transform_points,
)
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.rng import RngLike, as_generator

#: Ray parameters below this are behind the camera (no hit).
_EPS = 1e-9


@dataclass(frozen=True)
class Box:
    """Upright box: ``size`` (x, y, z) m, bottom centre at ``(x, y, 0)``, heading ``yaw``."""

    size: tuple[float, float, float] = (0.2, 0.2, 0.2)
    xy: tuple[float, float] = (1.0, 0.0)
    yaw: float = 0.0

    @property
    def pose(self) -> FloatArray:
        """Pose of the box's centre in ``odom``."""
        return make_pose([self.xy[0], self.xy[1], 0.5 * self.size[2]], quat_from_yaw(self.yaw))


@dataclass(frozen=True)
class Cylinder:
    """Upright cylinder: ``radius``, ``height`` m, axis through ``(x, y)``, on the ground."""

    radius: float = 0.1
    height: float = 0.2
    xy: tuple[float, float] = (1.0, 0.0)

    @property
    def pose(self) -> FloatArray:
        return make_pose([self.xy[0], self.xy[1], 0.5 * self.height])


@dataclass(frozen=True)
class Sphere:
    """Sphere of ``radius`` resting on the ground at ``(x, y)``."""

    radius: float = 0.15
    xy: tuple[float, float] = (1.0, 0.0)

    @property
    def pose(self) -> FloatArray:
        return make_pose([self.xy[0], self.xy[1], self.radius])


Shape = Box | Cylinder | Sphere


@dataclass(frozen=True)
class Scene:
    """Ground plane (optional) and shapes, all in ``odom``."""

    shapes: tuple[Shape, ...] = ()
    ground: bool = True


@dataclass(frozen=True)
class SyntheticKinect:
    """Renders :class:`Scene` s as organized clouds from a camera mounted on the robot."""

    mount: CameraMount = field(default_factory=CameraMount)
    noise: DepthNoise = field(default_factory=DepthNoise)

    def camera_pose(self, robot_pose: ArrayLike = IDENTITY_POSE) -> FloatArray:
        """``odom_T_optical`` ``(7,)`` for the robot's ``odom_T_base``."""
        return compose(np.asarray(robot_pose, dtype=np.float64), self.mount.base_T_optical)

    def render(
        self, scene: Scene, robot_pose: ArrayLike = IDENTITY_POSE, rng: RngLike = None
    ) -> NDArray[np.float32]:
        """``(H, W, 3)`` float32 points in the optical frame, NaN where there is no return."""
        gen = as_generator(rng)
        intr = self.mount.intrinsics
        dirs_opt = intr.ray_directions()
        cam = self.camera_pose(robot_pose)
        origin = cam[:3]
        dirs = quat_rotate(cam[3:], dirs_opt.reshape(-1, 3))
        depth = np.full(len(dirs), np.inf)
        if scene.ground:
            depth = np.minimum(depth, _hit_ground(origin, dirs))
        for shape in scene.shapes:
            depth = np.minimum(depth, _hit(shape, origin, dirs))
        hit = np.isfinite(depth)
        depth[hit] += self.noise.sigma(depth[hit]) * gen.standard_normal(int(hit.sum()))
        valid = hit & (depth >= intr.min_range) & (depth <= intr.max_range)
        points = dirs_opt.reshape(-1, 3) * depth[:, None]
        points[~valid] = np.nan
        out: NDArray[np.float32] = points.reshape(intr.height, intr.width, 3).astype(np.float32)
        return out


def _first_positive(t: FloatArray) -> FloatArray:
    return np.where(t > _EPS, t, np.inf)


def _hit_ground(origin: FloatArray, dirs: FloatArray) -> FloatArray:
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -origin[2] / dirs[:, 2]
    return _first_positive(np.nan_to_num(t, nan=-1.0, posinf=-1.0, neginf=-1.0))


def _to_local(shape: Shape, origin: FloatArray, dirs: FloatArray) -> tuple[FloatArray, FloatArray]:
    inv = inverse(shape.pose)
    return transform_points(inv, origin), quat_rotate(inv[3:], dirs)


def _hit(shape: Shape, origin: FloatArray, dirs: FloatArray) -> FloatArray:
    o, d = _to_local(shape, origin, dirs)
    if isinstance(shape, Box):
        return _hit_box(np.asarray(shape.size) / 2.0, o, d)
    if isinstance(shape, Cylinder):
        return _hit_cylinder(shape.radius, shape.height / 2.0, o, d)
    if isinstance(shape, Sphere):
        return _hit_sphere(shape.radius, o, d)
    msg = f"unknown shape {type(shape).__name__}"
    raise FeaturesError(msg)


def _hit_box(half: FloatArray, o: FloatArray, d: FloatArray) -> FloatArray:
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1 = (-half - o) * inv
        t2 = (half - o) * inv
    t_near = np.nanmax(np.minimum(t1, t2), axis=1)
    t_far = np.nanmin(np.maximum(t1, t2), axis=1)
    ok = (t_near <= t_far) & (t_far > _EPS)
    return np.where(ok, _first_positive(t_near), np.inf)


def _hit_cylinder(radius: float, half_h: float, o: FloatArray, d: FloatArray) -> FloatArray:
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    b = 2.0 * (o[0] * d[:, 0] + o[1] * d[:, 1])
    c = o[0] ** 2 + o[1] ** 2 - radius**2
    disc = b * b - 4.0 * a * c
    best = np.full(len(d), np.inf)
    ok = (disc >= 0.0) & (a > _EPS)
    sq = np.sqrt(np.where(ok, disc, 0.0))
    safe_a = np.where(ok, a, 1.0)
    for t in ((-b - sq) / (2.0 * safe_a), (-b + sq) / (2.0 * safe_a)):
        z = o[2] + t * d[:, 2]
        good = ok & (t > _EPS) & (np.abs(z) <= half_h)
        best = np.where(good, np.minimum(best, t), best)
    for cap in (-half_h, half_h):
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (cap - o[2]) / d[:, 2]
        x = o[0] + t * d[:, 0]
        y = o[1] + t * d[:, 1]
        good = np.isfinite(t) & (t > _EPS) & (x * x + y * y <= radius**2)
        best = np.where(good, np.minimum(best, t), best)
    return best


def _hit_sphere(radius: float, o: FloatArray, d: FloatArray) -> FloatArray:
    a = np.sum(d * d, axis=1)
    b = 2.0 * (d @ o)
    c = o @ o - radius**2
    disc = b * b - 4.0 * a * c
    ok = disc >= 0.0
    sq = np.sqrt(np.where(ok, disc, 0.0))
    t0 = (-b - sq) / (2.0 * a)
    t1 = (-b + sq) / (2.0 * a)
    t = np.where(t0 > _EPS, t0, t1)
    return np.where(ok & (t > _EPS), t, np.inf)


# ------------------------------------------------------------------ ground truth for tests


def surface_distance(shape: Shape, points: ArrayLike) -> FloatArray:
    """Unsigned distance (m) of ``odom`` points ``(N, 3)`` to the shape's surface."""
    p = transform_points(inverse(shape.pose), np.asarray(points, dtype=np.float64))
    if isinstance(shape, Sphere):
        sphere: FloatArray = np.abs(np.linalg.norm(p, axis=1) - shape.radius)
        return sphere
    if isinstance(shape, Cylinder):
        radial = np.linalg.norm(p[:, :2], axis=1) - shape.radius
        axial = np.abs(p[:, 2]) - shape.height / 2.0
        return _box_like_distance(np.stack([radial, axial], axis=1))
    if isinstance(shape, Box):
        q = np.abs(p) - np.asarray(shape.size) / 2.0
        return _box_like_distance(q)
    msg = f"unknown shape {type(shape).__name__}"
    raise FeaturesError(msg)


def _box_like_distance(q: FloatArray) -> FloatArray:
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    inside = np.minimum(np.max(q, axis=1), 0.0)
    out: FloatArray = np.abs(outside + inside)
    return out
