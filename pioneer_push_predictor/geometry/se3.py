"""Rigid-body geometry on numpy arrays: quaternions, poses, SE(2) helpers.

Conventions, stated once for the whole project:

- A **quaternion** is a ``(..., 4)`` array ``[qx, qy, qz, qw]`` (scalar last, as ROS
  messages). MuJoCo's ``[w, x, y, z]`` is converted only by :func:`quat_from_wxyz` /
  :func:`quat_to_wxyz`.
- A **pose** is a ``(..., 7)`` array ``[x, y, z, qx, qy, qz, qw]``: translation in metres,
  then the rotation. A pose ``a_T_b`` maps coordinates in frame ``b`` to frame ``a``; the
  pose of a body in the world is ``world_T_body``. Composition ``compose(a, b)`` is
  ``a ∘ b`` (apply ``b`` first, then ``a``), as the paper's ``v ∘ m``.
- Everything is vectorised over leading batch dimensions, which broadcast.
- Rotations are proper (det +1); ``q`` and ``-q`` are the same rotation.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pioneer_push_predictor.geometry.errors import GeometryError
from pioneer_push_predictor.rng import RngLike, as_generator

FloatArray = NDArray[np.float64]

#: Quaternions whose norm is below this are rejected by :func:`quat_normalize`.
MIN_QUAT_NORM = 1e-12

IDENTITY_QUAT: FloatArray = np.array([0.0, 0.0, 0.0, 1.0])
IDENTITY_POSE: FloatArray = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])


def as_float(x: ArrayLike, last: int, what: str) -> FloatArray:
    """``x`` as a float64 array whose last axis has length ``last``; raises
    :class:`GeometryError` (naming ``what``) otherwise. Every function taking poses or
    quaternions checks its input with it."""
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != last:
        msg = f"{what} must have shape (..., {last}), got {arr.shape}"
        raise GeometryError(msg)
    return arr


# --------------------------------------------------------------------------- quaternions


def quat_normalize(q: ArrayLike) -> FloatArray:
    """Unit quaternions ``(..., 4)``; raises :class:`GeometryError` on (near-)zero norm."""
    q = as_float(q, 4, "quaternion")
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(~np.isfinite(norm)) or np.any(norm < MIN_QUAT_NORM):
        msg = "quaternion with zero or non-finite norm cannot be normalised"
        raise GeometryError(msg)
    out: FloatArray = q / norm
    return out


def quat_canonical(q: ArrayLike) -> FloatArray:
    """The representative of ``±q`` with ``qw >= 0`` (same rotation)."""
    q = as_float(q, 4, "quaternion")
    return np.where(q[..., 3:4] < 0.0, -q, q)


def quat_conjugate(q: ArrayLike) -> FloatArray:
    """Inverse rotation of unit quaternions: ``[-x, -y, -z, w]``."""
    q = as_float(q, 4, "quaternion")
    out: FloatArray = q * np.array([-1.0, -1.0, -1.0, 1.0])
    return out


def _batch(a: FloatArray, b: FloatArray) -> tuple[int, ...]:
    """The broadcast batch shape of two ``(..., n)`` arrays (the common case first)."""
    if a.shape[:-1] == b.shape[:-1]:
        return a.shape[:-1]
    return np.broadcast_shapes(a.shape[:-1], b.shape[:-1])


def quat_multiply(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Hamilton product ``a ⊗ b`` (rotate by ``b`` first, then ``a``)."""
    a = as_float(a, 4, "quaternion")
    b = as_float(b, 4, "quaternion")
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    out: FloatArray = np.empty((*_batch(a, b), 4))
    out[..., 0] = aw * bx + ax * bw + ay * bz - az * by
    out[..., 1] = aw * by - ax * bz + ay * bw + az * bx
    out[..., 2] = aw * bz + ax * by - ay * bx + az * bw
    out[..., 3] = aw * bw - ax * bx - ay * by - az * bz
    return out


def quat_rotate(q: ArrayLike, v: ArrayLike) -> FloatArray:
    """Rotate vectors ``(..., 3)`` by unit quaternions ``(..., 4)``."""
    q = as_float(q, 4, "quaternion")
    v = as_float(v, 3, "vector")
    xyz = q[..., :3]
    w = q[..., 3:4]
    t = _cross(xyz, v)
    t *= 2.0
    return v + w * t + _cross(xyz, t)


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    """``a × b`` over the last axis (numpy's ``cross`` is several times slower on small
    batches: it moves axes around on every call)."""
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    out: FloatArray = np.empty((*_batch(a, b), 3))
    out[..., 0] = ay * bz - az * by
    out[..., 1] = az * bx - ax * bz
    out[..., 2] = ax * by - ay * bx
    return out


def quat_to_matrix(q: ArrayLike) -> FloatArray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)``."""
    q = as_float(q, 4, "quaternion")
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    m = np.stack(
        [
            1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
            2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
            2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy),
        ],
        axis=-1,
    )  # fmt: skip
    return m.reshape(q.shape[:-1] + (3, 3))


def matrix_to_quat(m: ArrayLike) -> FloatArray:
    """Unit quaternions ``(..., 4)`` with ``qw >= 0`` of rotation matrices ``(..., 3, 3)``.

    Uses the largest-pivot method (Shepperd), stable for every rotation.
    """
    m = np.asarray(m, dtype=np.float64)
    if m.ndim < 2 or m.shape[-2:] != (3, 3):
        msg = f"rotation matrix must have shape (..., 3, 3), got {m.shape}"
        raise GeometryError(msg)
    batch = m.shape[:-2]
    m = m.reshape(-1, 3, 3)
    m00, m11, m22 = m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]
    trace = m00 + m11 + m22
    pivots = np.stack([trace, m00, m11, m22], axis=-1)
    choice = np.argmax(pivots, axis=-1)
    q = np.empty((m.shape[0], 4))
    # Case w largest.
    i = choice == 0
    s = np.sqrt(np.maximum(1.0 + trace[i], 0.0)) * 2.0
    q[i] = np.stack(
        [(m[i, 2, 1] - m[i, 1, 2]) / s, (m[i, 0, 2] - m[i, 2, 0]) / s,
         (m[i, 1, 0] - m[i, 0, 1]) / s, 0.25 * s], axis=-1)  # fmt: skip
    # Case x largest.
    i = choice == 1
    s = np.sqrt(np.maximum(1.0 + m00[i] - m11[i] - m22[i], 0.0)) * 2.0
    q[i] = np.stack(
        [0.25 * s, (m[i, 0, 1] + m[i, 1, 0]) / s, (m[i, 0, 2] + m[i, 2, 0]) / s,
         (m[i, 2, 1] - m[i, 1, 2]) / s], axis=-1)  # fmt: skip
    # Case y largest.
    i = choice == 2
    s = np.sqrt(np.maximum(1.0 + m11[i] - m00[i] - m22[i], 0.0)) * 2.0
    q[i] = np.stack(
        [(m[i, 0, 1] + m[i, 1, 0]) / s, 0.25 * s, (m[i, 1, 2] + m[i, 2, 1]) / s,
         (m[i, 0, 2] - m[i, 2, 0]) / s], axis=-1)  # fmt: skip
    # Case z largest.
    i = choice == 3
    s = np.sqrt(np.maximum(1.0 + m22[i] - m00[i] - m11[i], 0.0)) * 2.0
    q[i] = np.stack(
        [(m[i, 0, 2] + m[i, 2, 0]) / s, (m[i, 1, 2] + m[i, 2, 1]) / s, 0.25 * s,
         (m[i, 1, 0] - m[i, 0, 1]) / s], axis=-1)  # fmt: skip
    q = quat_canonical(quat_normalize(q))
    return q.reshape(batch + (4,))


def quat_from_axis_angle(axis: ArrayLike, angle: ArrayLike) -> FloatArray:
    """Quaternions for rotations by ``angle`` (rad) about unit ``axis`` ``(..., 3)``."""
    axis = as_float(axis, 3, "axis")
    half = 0.5 * np.asarray(angle, dtype=np.float64)[..., None]
    return np.concatenate([axis * np.sin(half), np.cos(half)], axis=-1)


def quat_from_rotvec(rotvec: ArrayLike) -> FloatArray:
    """Exponential map: rotation vectors ``(..., 3)`` (axis × angle, rad) → quaternions."""
    rotvec = as_float(rotvec, 3, "rotation vector")
    angle = np.linalg.norm(rotvec, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(half)/angle, with its limit 1/2 at zero.
    scale = np.where(angle > 1e-8, np.sin(half) / np.where(angle > 1e-8, angle, 1.0),
                     0.5 - angle**2 / 48.0)  # fmt: skip
    return np.concatenate([rotvec * scale, np.cos(half)], axis=-1)


def quat_to_rotvec(q: ArrayLike) -> FloatArray:
    """Logarithm map: unit quaternions → rotation vectors ``(..., 3)``, angle in [0, π]."""
    q = quat_canonical(as_float(q, 4, "quaternion"))
    xyz = q[..., :3]
    sin_half = np.linalg.norm(xyz, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(sin_half, q[..., 3:4])
    scale = np.where(sin_half > 1e-8, angle / np.where(sin_half > 1e-8, sin_half, 1.0), 2.0)
    return xyz * scale


def quat_from_yaw(yaw: ArrayLike) -> FloatArray:
    """Quaternions ``(..., 4)`` of rotations by ``yaw`` (rad) about +z."""
    half = 0.5 * np.asarray(yaw, dtype=np.float64)
    zeros = np.zeros_like(half)
    return np.stack([zeros, zeros, np.sin(half), np.cos(half)], axis=-1)


def yaw_from_quat(q: ArrayLike) -> FloatArray:
    """Heading (rad, in (-π, π]) of the rotated x axis projected on the ground plane."""
    q = as_float(q, 4, "quaternion")
    x, y, z, w = np.moveaxis(q, -1, 0)
    yaw: FloatArray = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return yaw


def quat_distance(q1: ArrayLike, q2: ArrayLike) -> FloatArray:
    """The paper's angular distance ``1 − (q1·q2)²`` in [0, 1]; 0 for the same rotation."""
    q1 = as_float(q1, 4, "quaternion")
    q2 = as_float(q2, 4, "quaternion")
    dot = np.sum(q1 * q2, axis=-1)
    out: FloatArray = np.clip(1.0 - dot * dot, 0.0, 1.0)
    return out


def quat_angle(q1: ArrayLike, q2: ArrayLike) -> FloatArray:
    """Geodesic angle (rad, in [0, π]) between the rotations of unit quaternions."""
    q1 = as_float(q1, 4, "quaternion")
    q2 = as_float(q2, 4, "quaternion")
    dot = np.abs(np.sum(q1 * q2, axis=-1))
    angle: FloatArray = 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))
    return angle


def quat_from_wxyz(q_wxyz: ArrayLike) -> FloatArray:
    """MuJoCo ``[w, x, y, z]`` → project ``[x, y, z, w]``."""
    q = as_float(q_wxyz, 4, "quaternion")
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def quat_to_wxyz(q: ArrayLike) -> FloatArray:
    """Project ``[x, y, z, w]`` → MuJoCo ``[w, x, y, z]``."""
    q = as_float(q, 4, "quaternion")
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


# --------------------------------------------------------------------------- poses


def make_pose(position: ArrayLike, quat: ArrayLike | None = None) -> FloatArray:
    """Poses ``(..., 7)`` from positions ``(..., 3)`` and quaternions (identity if None)."""
    position = as_float(position, 3, "position")
    quat = IDENTITY_QUAT if quat is None else as_float(quat, 4, "quaternion")
    batch = np.broadcast_shapes(position.shape[:-1], quat.shape[:-1])
    return np.concatenate(
        [np.broadcast_to(position, batch + (3,)), np.broadcast_to(quat, batch + (4,))], axis=-1
    )


def pose_position(pose: ArrayLike) -> FloatArray:
    """Translations ``(..., 3)`` of poses ``(..., 7)``."""
    return as_float(pose, 7, "pose")[..., :3]


def pose_quat(pose: ArrayLike) -> FloatArray:
    """Rotations ``(..., 4)`` of poses ``(..., 7)``."""
    return as_float(pose, 7, "pose")[..., 3:]


def compose(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """``a ∘ b``: the pose ``b`` expressed in ``a``'s parent frame."""
    a = as_float(a, 7, "pose")
    b = as_float(b, 7, "pose")
    out: FloatArray = np.empty((*_batch(a, b), 7))
    out[..., :3] = a[..., :3] + quat_rotate(a[..., 3:], b[..., :3])
    out[..., 3:] = quat_multiply(a[..., 3:], b[..., 3:])
    return out


def inverse(pose: ArrayLike) -> FloatArray:
    """``p⁻¹ = (−q⁻¹ t, q⁻¹)``."""
    pose = as_float(pose, 7, "pose")
    q_inv = quat_conjugate(pose[..., 3:])
    return np.concatenate([-quat_rotate(q_inv, pose[..., :3]), q_inv], axis=-1)


def relative(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """``a⁻¹ ∘ b``: pose ``b`` seen from frame ``a`` (the paper's ``u = v⁻¹ ∘ s``)."""
    return compose(inverse(a), b)


def transform_points(pose: ArrayLike, points: ArrayLike) -> FloatArray:
    """Apply poses ``(..., 7)`` to points ``(..., 3)`` (frame → parent)."""
    pose = as_float(pose, 7, "pose")
    points = as_float(points, 3, "points")
    return pose[..., :3] + quat_rotate(pose[..., 3:], points)


def pose_to_matrix(pose: ArrayLike) -> FloatArray:
    """Homogeneous matrices ``(..., 4, 4)`` of poses ``(..., 7)``."""
    pose = as_float(pose, 7, "pose")
    m = np.zeros(pose.shape[:-1] + (4, 4))
    m[..., :3, :3] = quat_to_matrix(pose[..., 3:])
    m[..., :3, 3] = pose[..., :3]
    m[..., 3, 3] = 1.0
    return m


def matrix_to_pose(m: ArrayLike) -> FloatArray:
    """Poses ``(..., 7)`` (``qw >= 0``) of homogeneous matrices ``(..., 4, 4)``."""
    m = np.asarray(m, dtype=np.float64)
    if m.ndim < 2 or m.shape[-2:] != (4, 4):
        msg = f"homogeneous matrix must have shape (..., 4, 4), got {m.shape}"
        raise GeometryError(msg)
    return np.concatenate([m[..., :3, 3], matrix_to_quat(m[..., :3, :3])], axis=-1)


def pose_distance(a: ArrayLike, b: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """``(d_lin, d_ang)``: Euclidean distance of positions (m) and :func:`quat_distance`."""
    a = as_float(a, 7, "pose")
    b = as_float(b, 7, "pose")
    d_lin = np.linalg.norm(a[..., :3] - b[..., :3], axis=-1)
    return d_lin, quat_distance(a[..., 3:], b[..., 3:])


# --------------------------------------------------------------------------- planar (SE(2))


def pose_from_se2(se2: ArrayLike, z: ArrayLike = 0.0) -> FloatArray:
    """Lift planar poses ``(..., 3)`` ``[x, y, yaw]`` to poses ``(..., 7)`` at height ``z``."""
    se2 = as_float(se2, 3, "SE(2) pose")
    z = np.broadcast_to(np.asarray(z, dtype=np.float64), se2.shape[:-1])
    position = np.stack([se2[..., 0], se2[..., 1], z], axis=-1)
    return np.concatenate([position, quat_from_yaw(se2[..., 2])], axis=-1)


def pose_to_se2(pose: ArrayLike) -> FloatArray:
    """Project poses ``(..., 7)`` on the ground plane: ``[x, y, yaw]``."""
    pose = as_float(pose, 7, "pose")
    return np.stack([pose[..., 0], pose[..., 1], yaw_from_quat(pose[..., 3:])], axis=-1)


def wrap_angle(angle: ArrayLike) -> FloatArray:
    """Angles wrapped to [-π, π)."""
    angle = np.asarray(angle, dtype=np.float64)
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


# --------------------------------------------------------------------------- random


def random_quats(rng: RngLike = None, shape: tuple[int, ...] = ()) -> FloatArray:
    """Uniformly distributed unit quaternions ``shape + (4,)`` (Haar measure on SO(3))."""
    gen = as_generator(rng)
    q = gen.normal(size=shape + (4,))
    out: FloatArray = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return out


def random_poses(
    rng: RngLike = None, shape: tuple[int, ...] = (), translation_scale: float = 1.0
) -> FloatArray:
    """Poses with uniform rotations and Gaussian translations of std ``translation_scale``."""
    gen = as_generator(rng)
    position = gen.normal(scale=translation_scale, size=shape + (3,))
    return np.concatenate([position, random_quats(gen, shape)], axis=-1)
