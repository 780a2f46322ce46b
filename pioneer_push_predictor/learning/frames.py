"""Contact frames of the learning core (a documented choice, see below).

The features' own frames (z = outward normal, x = principal curvature direction) are
ambiguous about the normal on flat and umbilic patches (docs/method.md). Every pose the
learning core stores relative to a feature (``u = v⁻¹ ∘ s``, the motion ``m_v``) is
therefore expressed in the feature's **contact frame**: same origin and z (the normal), x
the tangent-plane projection of world up (+z), or, where the normal is (nearly) vertical,
of the feature's own x. For the Pioneer's world (gravity along −z, a planar ground) this
is unique on every vertical or sloped surface, so training and prediction agree on it.
The query density still applies its random rotation about the normal; the
reachability projection then restores an upright link.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.geometry import matrix_to_quat, quat_to_matrix
from pioneer_push_predictor.geometry.se3 import FloatArray, as_float

#: Below this ``|n × up|`` a normal counts as vertical (≈ 8°) and x falls back to the feature's.
VERTICAL_NORMAL_SIN = 0.15
UP = np.array([0.0, 0.0, 1.0])


def _frame_from_z_and_hint(z: FloatArray, hint: FloatArray) -> FloatArray:
    x = hint - np.sum(hint * z, axis=-1, keepdims=True) * z
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def contact_frames(feature_poses: ArrayLike) -> FloatArray:
    """Contact frames ``(N, 7)`` (module docstring) of feature poses ``(N, 7)`` (world)."""
    poses = as_float(feature_poses, 7, "feature poses").reshape(-1, 7)
    rot = quat_to_matrix(poses[:, 3:])
    z = rot[:, :, 2]
    vertical = np.linalg.norm(np.cross(z, UP), axis=-1) < VERTICAL_NORMAL_SIN
    hint = np.where(vertical[:, None], rot[:, :, 0], UP)
    q = matrix_to_quat(_frame_from_z_and_hint(z, hint))
    return np.concatenate([poses[:, :3], q], axis=-1)


def ground_frames(feature_poses: ArrayLike, ground_z: float = 0.0) -> FloatArray:
    """Environment frames ``z_j`` ``(N, 7)``: the ground point below each feature, upright.

    Origin: the feature's position dropped to ``ground_z``; z axis up; x the horizontal
    projection of the feature's outward normal (or of its contact-frame x when the normal
    is vertical).
    """
    poses = as_float(feature_poses, 7, "feature poses").reshape(-1, 7)
    rot = quat_to_matrix(contact_frames(poses)[:, 3:])
    normal = rot[:, :, 2]
    vertical = np.linalg.norm(np.cross(normal, UP), axis=-1) < VERTICAL_NORMAL_SIN
    hint = np.where(vertical[:, None], rot[:, :, 0], normal)
    frame = _frame_from_z_and_hint(np.broadcast_to(UP, hint.shape), hint)
    position = poses[:, :3].copy()
    position[:, 2] = ground_z
    return np.concatenate([position, matrix_to_quat(frame)], axis=-1)
