"""Models from datasets: training on the paper's training set (or on recorded bags), the
shipped default model and bandwidth tuning on the validation set. Pure core, no ROS.
The datasets themselves are made by :mod:`pioneer_push_predictor.experiments`."""

from pioneer_push_predictor.training.bags import (
    DURATION_STEP,
    MAX_LINK_GAP,
    BagPushes,
    PushSkippedError,
    SkippedPush,
    SkipReason,
    find_bags,
    train_from_bags,
    training_push_from_recorded,
    training_pushes_from_bags,
)
from pioneer_push_predictor.training.calibrate import fit_calibration
from pioneer_push_predictor.training.errors import TrainingError
from pioneer_push_predictor.training.model import (
    DEFAULT_MAX_PUSHES,
    DEFAULT_SEED,
    train_from_push_set,
)
from pioneer_push_predictor.training.tune import (
    CONTEXT_GRID,
    GRID,
    TUNING_BUDGET,
    TuningResult,
    adopt_tuning,
    recalibrate_model,
    tune_bandwidths,
    tune_model,
)

__all__ = [
    "CONTEXT_GRID",
    "DEFAULT_MAX_PUSHES",
    "DEFAULT_SEED",
    "DURATION_STEP",
    "GRID",
    "MAX_LINK_GAP",
    "TUNING_BUDGET",
    "BagPushes",
    "PushSkippedError",
    "SkipReason",
    "SkippedPush",
    "TrainingError",
    "TuningResult",
    "adopt_tuning",
    "find_bags",
    "fit_calibration",
    "recalibrate_model",
    "train_from_bags",
    "train_from_push_set",
    "training_push_from_recorded",
    "training_pushes_from_bags",
    "tune_bandwidths",
    "tune_model",
]
