"""The paper's error measures (§V-E, SPEC §8).

``d_lin``: Euclidean distance of the final positions (m); ``d_ang = 1 − (q_test · q_pred)²``
(0 for the same orientation, 1 for a half turn; antipodal quaternions agree);
``d_norm = d_ang / 2 + d_lin / (2 L)`` with ``L`` = :data:`NORMALISATION_LENGTH` (the
linear push's length, 0.1 m/s × 4 s).

Frames: a learned predictor tracks the object frame it estimated from the point cloud
(centroid and covariance axes), not the true one. Its prediction is a rigid world motion
``W`` (``predicted = W ∘ estimated start``); :func:`predicted_true_poses` applies ``W`` to
the object's true start pose, so every predictor is scored against the same truth: the
true object frame's final pose.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.geometry import compose
from pioneer_push_predictor.geometry.se3 import FloatArray, _as_float
from pioneer_push_predictor.learning import PushPrediction, object_displacement

#: ``L`` of ``d_norm`` (m): 0.1 m/s × 4 s (paper §V-E).
NORMALISATION_LENGTH = 0.4


class PoseErrors(NamedTuple):
    """``(N,)`` errors of N predictions against one true pose."""

    d_lin: FloatArray
    d_ang: FloatArray
    d_norm: FloatArray


def pose_errors(
    true_pose: ArrayLike, predicted: ArrayLike, length: float = NORMALISATION_LENGTH
) -> PoseErrors:
    """Errors of predicted poses ``(N, 7)`` (or ``(7,)``) against ``true_pose`` ``(7,)``."""
    t = _as_float(true_pose, 7, "true pose").reshape(7)
    p = _as_float(predicted, 7, "predicted poses").reshape(-1, 7)
    d_lin = np.linalg.norm(p[:, :3] - t[:3], axis=1)
    qt = t[3:] / np.linalg.norm(t[3:])
    qp = p[:, 3:] / np.linalg.norm(p[:, 3:], axis=1, keepdims=True)
    d_ang = np.clip(1.0 - (qp @ qt) ** 2, 0.0, 1.0)
    return PoseErrors(d_lin, d_ang, 0.5 * d_ang + d_lin / (2.0 * length))


def predicted_true_poses(prediction: PushPrediction, true_start: ArrayLike) -> FloatArray:
    """``(N, 7)`` the prediction's world motions applied to the true start pose."""
    start = _as_float(true_start, 7, "true start pose").reshape(7)
    return compose(object_displacement(prediction), start)
