"""Screw motions: a rigid motion raised to a real power, ``m^s = exp(s · log m)``.

``m^s`` moves along the same screw as ``m`` (same axis, same pitch), ``s`` times as far:
``m^0`` is the identity, ``m^1 = m``, ``m^2 = m ∘ m``, ``(m^½)² = m``. For a planar motion
it is the constant-twist motion about the same centre of rotation. Raising commutes with a
change of frame, ``(f⁻¹ ∘ m ∘ f)^s = f⁻¹ ∘ m^s ∘ f``, so motions of frames attached to one
rigid body agree after raising.

The logarithm of SE(3) in closed form: rotation vector ``ω`` (angle ``θ = |ω|`` in
``[0, π]``) and ``ρ = V(ω)⁻¹ t`` with ``V = I + (1 − cos θ)/θ² [ω]× + (θ − sin θ)/θ³ [ω]×²``;
Taylor series below :data:`SMALL_ANGLE`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.geometry.se3 import (
    FloatArray,
    as_float,
    quat_from_rotvec,
    quat_to_rotvec,
)

#: Below this rotation angle (rad) the coefficients of V and V⁻¹ use their Taylor series.
SMALL_ANGLE = 1e-4


def _coefficients(theta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(a, b)`` of ``V = I + a [ω]× + b [ω]×²`` for angles ``theta`` ``(...,)``."""
    small = theta < SMALL_ANGLE
    t = np.where(small, 1.0, theta)
    t2 = t * t
    a = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(t)) / t2)
    b = np.where(small, 1.0 / 6.0 - theta**2 / 120.0, (t - np.sin(t)) / (t2 * t))
    return a, b


def _inverse_coefficient(theta: FloatArray) -> FloatArray:
    """``c`` of ``V⁻¹ = I − ½ [ω]× + c [ω]×²``."""
    small = theta < SMALL_ANGLE
    t = np.where(small, 1.0, theta)
    big = (1.0 - t * np.sin(t) / (2.0 * (1.0 - np.cos(t)))) / (t * t)
    out: FloatArray = np.where(small, 1.0 / 12.0 + theta**2 / 720.0, big)
    return out


def _apply(omega: FloatArray, first: FloatArray, second: FloatArray, x: FloatArray) -> FloatArray:
    """``x + first [ω]× x + second [ω]×² x`` over a batch (coefficients ``(...,)``)."""
    wx = np.cross(omega, x)
    wwx = np.cross(omega, wx)
    out: FloatArray = x + first[..., None] * wx + second[..., None] * wwx
    return out


def pose_log(pose: ArrayLike) -> FloatArray:
    """``(..., 6)`` twists ``[ρ, ω]`` with ``exp([ρ, ω]) = pose`` (rotation angle in [0, π])."""
    pose = as_float(pose, 7, "pose")
    omega = quat_to_rotvec(pose[..., 3:])
    theta = np.linalg.norm(omega, axis=-1)
    rho = _apply(omega, np.full(theta.shape, -0.5), _inverse_coefficient(theta), pose[..., :3])
    return np.concatenate([rho, omega], axis=-1)


def pose_exp(twist: ArrayLike) -> FloatArray:
    """``(..., 7)`` poses of twists ``[ρ, ω]`` ``(..., 6)`` (the inverse of :func:`pose_log`)."""
    twist = as_float(twist, 6, "twist")
    rho, omega = twist[..., :3], twist[..., 3:]
    a, b = _coefficients(np.linalg.norm(omega, axis=-1))
    return np.concatenate([_apply(omega, a, b, rho), quat_from_rotvec(omega)], axis=-1)


def pose_power(pose: ArrayLike, s: ArrayLike) -> FloatArray:
    """``pose^s = exp(s · log pose)`` for poses ``(..., 7)`` and powers ``s`` ``(...,)``
    (broadcast). A half turn's screw axis is either of its two senses."""
    twist = pose_log(pose)
    s = np.asarray(s, dtype=np.float64)[..., None]
    return pose_exp(twist * s)
