"""How predictions are scored (pure core): the paper's pose errors ``d_lin``, ``d_ang``,
``d_norm`` and the calibration checks. Training (tuning on the validation set) and the
evaluation both use them."""

from pioneer_push_predictor.metrics.pose import (
    COVER_DISTANCE,
    COVER_YAW,
    NORMALISATION_LENGTH,
    Coverage,
    PoseErrors,
    coverage,
    hull_distance,
    pose_errors,
    predicted_true_poses,
)

__all__ = [
    "COVER_DISTANCE",
    "COVER_YAW",
    "NORMALISATION_LENGTH",
    "Coverage",
    "PoseErrors",
    "coverage",
    "hull_distance",
    "pose_errors",
    "predicted_true_poses",
]
