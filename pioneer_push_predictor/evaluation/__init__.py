"""The paper's evaluation protocol (§V): test pushes, predictors, metrics, reports.
Pure core, no ROS."""

from pioneer_push_predictor.evaluation.errors import EvaluationError
from pioneer_push_predictor.evaluation.protocol import (
    PAPER_OBJECTS,
    PAPER_PREDICTORS,
    EvaluationSettings,
    ObjectPushes,
    Outcome,
    evaluate,
    predict_all,
    test_pushes,
)
from pioneer_push_predictor.evaluation.report import (
    predictor_label,
    summary_rows,
    table_markdown,
    write_plots,
    write_report,
    write_summary,
    write_table,
)
from pioneer_push_predictor.metrics import (
    NORMALISATION_LENGTH,
    PoseErrors,
    pose_errors,
    predicted_true_poses,
)

__all__ = [
    "NORMALISATION_LENGTH",
    "PAPER_OBJECTS",
    "PAPER_PREDICTORS",
    "EvaluationError",
    "EvaluationSettings",
    "ObjectPushes",
    "Outcome",
    "PoseErrors",
    "evaluate",
    "pose_errors",
    "predict_all",
    "predicted_true_poses",
    "predictor_label",
    "summary_rows",
    "table_markdown",
    "test_pushes",
    "write_plots",
    "write_report",
    "write_summary",
    "write_table",
]
