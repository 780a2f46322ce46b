"""How predictions are scored (pure core): the paper's pose errors ``d_lin``, ``d_ang``,
``d_norm``, the spread check and the scores of a predictive density. Training (tuning on
the validation set) and the evaluation both use them."""

from pioneer_push_predictor.metrics.density import (
    YAW_LENGTH,
    DensityScores,
    PlanarMixture,
    score_density,
)
from pioneer_push_predictor.metrics.pose import (
    COVER_DISTANCE,
    COVER_YAW,
    NORMALISATION_LENGTH,
    Coverage,
    PoseErrors,
    coverage,
    hull_distance,
    planar_poses,
    pose_errors,
    predicted_true_poses,
)

__all__ = [
    "COVER_DISTANCE",
    "COVER_YAW",
    "NORMALISATION_LENGTH",
    "YAW_LENGTH",
    "Coverage",
    "DensityScores",
    "PlanarMixture",
    "PoseErrors",
    "coverage",
    "hull_distance",
    "planar_poses",
    "pose_errors",
    "predicted_true_poses",
    "score_density",
]
