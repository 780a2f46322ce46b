"""The simulated-experiment layer (pure core, no ROS): camera shots, push rollouts as
typed jobs, query-density contacts, the paper's training and validation sets, datasets
for ``pioneer-push collect``, and :func:`run_jobs` that runs any batch of jobs on a
backend (this machine's processes or a Ray cluster) with a progress bar."""

from pioneer_push_predictor.experiments.collect import FORMAT_VERSION, collect, save_dataset
from pioneer_push_predictor.experiments.errors import CollectError, ExperimentError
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
from pioneer_push_predictor.experiments.shot import (
    SHOT_FRICTION,
    Shot,
    full_contact_link_pose,
    object_pose_on_ground,
    take_shot,
)
from pioneer_push_predictor.experiments.trainset import (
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

__all__ = [
    "ACTION_SETS",
    "FORMAT_VERSION",
    "SHOT_FRICTION",
    "SHOT_KEYS",
    "TRAINING_PLAN",
    "VALIDATION_PLAN",
    "Backend",
    "CollectError",
    "ExperimentError",
    "PushRecord",
    "PushSet",
    "PushSetPlan",
    "Rollout",
    "RolloutJob",
    "RunOptions",
    "Shot",
    "ShotPlan",
    "clear_worker_cache",
    "collect",
    "feasible_contacts",
    "full_contact_link_pose",
    "load_push_set",
    "make_push_set",
    "object_pose_on_ground",
    "run_jobs",
    "save_dataset",
    "save_push_set",
    "select_pushes",
    "simulate",
    "simulate_pushes",
    "take_shot",
    "worker_cache",
]
