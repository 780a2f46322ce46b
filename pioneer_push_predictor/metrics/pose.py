"""The paper's error measures (§V-E).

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
from pioneer_push_predictor.geometry.se3 import FloatArray, as_float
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
    t = as_float(true_pose, 7, "true pose").reshape(7)
    p = as_float(predicted, 7, "predicted poses").reshape(-1, 7)
    d_lin = np.linalg.norm(p[:, :3] - t[:3], axis=1)
    qt = t[3:] / np.linalg.norm(t[3:])
    qp = p[:, 3:] / np.linalg.norm(p[:, 3:], axis=1, keepdims=True)
    d_ang = np.clip(1.0 - (qp @ qt) ** 2, 0.0, 1.0)
    return PoseErrors(d_lin, d_ang, 0.5 * d_ang + d_lin / (2.0 * length))


def planar_poses(poses: ArrayLike) -> FloatArray:
    """``(N, 3)`` ``(x, y, yaw)`` of poses ``(N, 7)`` (or ``(7,)``)."""
    from pioneer_push_predictor.geometry import yaw_from_quat

    p = as_float(poses, 7, "poses").reshape(-1, 7)
    return np.column_stack([p[:, :2], yaw_from_quat(p[:, 3:])])


def predicted_true_poses(prediction: PushPrediction, true_start: ArrayLike) -> FloatArray:
    """``(N, 7)`` the prediction's world motions applied to the true start pose."""
    start = as_float(true_start, 7, "true start pose").reshape(7)
    return compose(object_displacement(prediction), start)


#: Calibration tolerances: the true final position counts as inside the
#: predicted spread within this distance (m) of the kept predictions' convex hull (2 cm
#: = 5 % of L), its yaw within this angle (rad, 3°) of the predicted yaw range.
COVER_DISTANCE = 0.02
COVER_YAW = float(np.deg2rad(3.0))


class Coverage(NamedTuple):
    """Whether one true final pose lies inside a prediction's spread.

    ``hull_distance``: m from the true ``(x, y)`` to the convex hull of the predicted
    positions (0 inside); ``yaw_gap``: rad outside the predicted yaw range (0 inside);
    ``position``/``yaw``/``both``: inside within the tolerances; ``spread``: m, mean
    distance of the predicted positions from their centroid (how wide the spread is).
    """

    hull_distance: float
    yaw_gap: float
    position: bool
    yaw: bool
    both: bool
    spread: float


def _hull_2d(points: FloatArray) -> FloatArray:
    """Counter-clockwise convex hull vertices of ``(N, 2)`` points (monotone chain);
    one or two points when degenerate."""
    pts = np.unique(np.round(points, 12), axis=0)
    if len(pts) <= 2:
        return pts

    def half(seq: FloatArray) -> list[FloatArray]:
        out: list[FloatArray] = []
        for p in seq:
            while len(out) >= 2:
                a, b = out[-2], out[-1]
                if (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) > 0.0:
                    break
                out.pop()
            out.append(p)
        return out

    lower, upper = half(pts), half(pts[::-1])
    hull = np.array(lower[:-1] + upper[:-1])
    return hull if len(hull) else pts[:1]


def _segment_distance(p: FloatArray, a: FloatArray, b: FloatArray) -> float:
    ab = b - a
    denom = float(ab @ ab)
    t = 0.0 if denom == 0.0 else float(np.clip((p - a) @ ab / denom, 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


def hull_distance(point: ArrayLike, points: ArrayLike) -> float:
    """Distance (m) from ``point`` ``(2,)`` to the convex hull of ``points`` ``(N, 2)``."""
    p = np.asarray(point, dtype=np.float64).reshape(2)
    hull = _hull_2d(np.asarray(points, dtype=np.float64).reshape(-1, 2))
    if len(hull) == 1:
        return float(np.linalg.norm(p - hull[0]))
    edges = list(zip(hull, np.roll(hull, -1, axis=0), strict=True))
    if len(hull) >= 3:
        cross = [(b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) for a, b in edges]
        if min(cross) >= 0.0:
            return 0.0
    return min(_segment_distance(p, a, b) for a, b in edges)


def coverage(
    true_pose: ArrayLike,
    predicted: ArrayLike,
    start_pose: ArrayLike,
    distance: float = COVER_DISTANCE,
    yaw_tolerance: float = COVER_YAW,
) -> Coverage:
    """Is the true final pose ``(7,)`` inside the spread of predictions ``(N, 7)``?

    Position: within ``distance`` of the predictions' convex hull on the ground; yaw: the
    true yaw change from ``start_pose`` within ``yaw_tolerance`` of the predicted yaw
    changes' range (wrapped to (−π, π] about the start).
    """
    from pioneer_push_predictor.geometry import yaw_from_quat

    t = as_float(true_pose, 7, "true pose").reshape(7)
    p = as_float(predicted, 7, "predicted poses").reshape(-1, 7)
    s = as_float(start_pose, 7, "start pose").reshape(7)
    d = hull_distance(t[:2], p[:, :2])
    start_yaw = float(yaw_from_quat(s[3:]))

    def turn(q):
        return np.angle(np.exp(1j * (np.asarray(yaw_from_quat(q)) - start_yaw)))

    true_turn = float(turn(t[3:]))
    pred_turn = np.atleast_1d(turn(p[:, 3:]))
    gap = float(max(pred_turn.min() - true_turn, true_turn - pred_turn.max(), 0.0))
    spread = float(np.linalg.norm(p[:, :2] - p[:, :2].mean(axis=0), axis=1).mean())
    pos_ok, yaw_ok = d <= distance, gap <= yaw_tolerance
    return Coverage(d, gap, bool(pos_ok), bool(yaw_ok), bool(pos_ok and yaw_ok), spread)
