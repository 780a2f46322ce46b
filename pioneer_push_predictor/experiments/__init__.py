"""The simulated-experiment layer (pure core, no ROS): camera shots, push rollouts as
typed jobs, query-density contacts, the paper's training and validation sets, datasets
(:class:`PushDataset`, a versioned file format), and :func:`run_jobs` that runs any batch
of jobs on a backend (this machine's processes or a Ray cluster) with a progress bar."""

from pioneer_push_predictor.experiments.collect import CollectPlan, collect
from pioneer_push_predictor.experiments.dataset import (
    DATASET_FORMAT_VERSION,
    PUSH_KEYS,
    SHOT_KEYS,
    ContactSource,
    PushDataset,
    ShotData,
    dataset_keys,
)
from pioneer_push_predictor.experiments.errors import CollectError, DatasetError, ExperimentError
from pioneer_push_predictor.experiments.pushes import (
    ACTION_SETS,
    PushRecord,
    feasible_contacts,
    simulate_pushes,
)
from pioneer_push_predictor.experiments.rollouts import Rollout, RolloutJob, simulate
from pioneer_push_predictor.experiments.runner import (
    Backend,
    RunOptions,
    clear_worker_cache,
    run_jobs,
    worker_cache,
)
from pioneer_push_predictor.experiments.shapes import (
    ShapePushes,
    shape_pushes,
    validation_objects,
)
from pioneer_push_predictor.experiments.shot import (
    SHOT_FRICTION,
    Shot,
    full_contact_link_pose,
    object_pose_on_ground,
    take_shot,
)
from pioneer_push_predictor.experiments.trainset import (
    ACTION_TRAINING_PLAN,
    ACTION_VALIDATION_PLAN,
    CURVED_TRAINING_PLAN,
    EXTRA_ACTION_TRAINING_PLAN,
    EXTRA_TRAINING_PLAN,
    TRAINING_PLAN,
    VALIDATION_PLAN,
    PushSet,
    PushSetPlan,
    ShotPlan,
    load_push_set,
    make_push_set,
    push_set_is_current,
    save_push_set,
    select_pushes,
)

__all__ = [
    "ACTION_SETS",
    "ACTION_TRAINING_PLAN",
    "ACTION_VALIDATION_PLAN",
    "CURVED_TRAINING_PLAN",
    "DATASET_FORMAT_VERSION",
    "EXTRA_ACTION_TRAINING_PLAN",
    "EXTRA_TRAINING_PLAN",
    "PUSH_KEYS",
    "SHOT_FRICTION",
    "SHOT_KEYS",
    "TRAINING_PLAN",
    "VALIDATION_PLAN",
    "Backend",
    "CollectError",
    "CollectPlan",
    "ContactSource",
    "DatasetError",
    "ExperimentError",
    "PushDataset",
    "PushRecord",
    "PushSet",
    "PushSetPlan",
    "Rollout",
    "RolloutJob",
    "RunOptions",
    "ShapePushes",
    "Shot",
    "ShotData",
    "ShotPlan",
    "clear_worker_cache",
    "collect",
    "dataset_keys",
    "feasible_contacts",
    "full_contact_link_pose",
    "load_push_set",
    "make_push_set",
    "object_pose_on_ground",
    "push_set_is_current",
    "run_jobs",
    "save_push_set",
    "select_pushes",
    "shape_pushes",
    "simulate",
    "simulate_pushes",
    "take_shot",
    "validation_objects",
    "worker_cache",
]
