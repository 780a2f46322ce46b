"""The paper's training and validation sets in the MuJoCo world, model training, the
shipped default model and bandwidth tuning on the validation set. Pure core, no ROS."""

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
from pioneer_push_predictor.training.errors import TrainingError
from pioneer_push_predictor.training.model import (
    DEFAULT_MAX_PUSHES,
    DEFAULT_SEED,
    default_model_path,
    train_from_push_set,
)
from pioneer_push_predictor.training.pushes import (
    ACTION_SETS,
    PushRecord,
    feasible_contacts,
    simulate_pushes,
)
from pioneer_push_predictor.training.shot import (
    Shot,
    full_contact_link_pose,
    object_pose_on_ground,
    take_shot,
)
from pioneer_push_predictor.training.trainset import (
    SHOT_KEYS,
    TRAINING_PLAN,
    VALIDATION_PLAN,
    PushSet,
    PushSetPlan,
    ShotPlan,
    load_push_set,
    make_push_set,
    save_push_set,
    select_pushes,
)
from pioneer_push_predictor.training.tune import (
    GRID,
    TUNING_BUDGET,
    TuningResult,
    tune_bandwidths,
    validation_score,
    with_bandwidths,
)

__all__ = [
    "ACTION_SETS",
    "DEFAULT_MAX_PUSHES",
    "DEFAULT_SEED",
    "DURATION_STEP",
    "GRID",
    "MAX_LINK_GAP",
    "SHOT_KEYS",
    "TRAINING_PLAN",
    "TUNING_BUDGET",
    "VALIDATION_PLAN",
    "BagPushes",
    "PushRecord",
    "PushSet",
    "PushSetPlan",
    "PushSkippedError",
    "Shot",
    "ShotPlan",
    "SkipReason",
    "SkippedPush",
    "TrainingError",
    "TuningResult",
    "default_model_path",
    "feasible_contacts",
    "find_bags",
    "full_contact_link_pose",
    "load_push_set",
    "make_push_set",
    "object_pose_on_ground",
    "save_push_set",
    "select_pushes",
    "simulate_pushes",
    "take_shot",
    "train_from_bags",
    "train_from_push_set",
    "training_push_from_recorded",
    "training_pushes_from_bags",
    "tune_bandwidths",
    "validation_score",
    "with_bandwidths",
]
