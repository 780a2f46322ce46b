"""The paper's test protocol (§V-B, SPEC §8) on any objects, for any predictors.

Per object: one camera shot (the object at :data:`TEST_POSE`, seen from
:data:`TEST_HEADING`), ``query_poses`` feasible contacts per link drawn from the query
density of the model's contact model on that shot, every action of the link's action set
``repeats`` times with friction sampled per rollout. Every predictor sees the same pushes:

- ``baseline``: paper §V-C (knows the true start pose);
- ``ro``, ``ro3oe``, ``ro5oe``: the model's product of experts with 0, 3, 5
  object–environment experts, from the shot's features and the push's link pose;
- ``oracle``: MuJoCo with the object's true shape and the mean friction (0.25) from the same
  start state (one prediction);
- ``ro_fc``, ``ro3oe_fc``: flat + curved (issue 8): the last ``--model`` and the
  ``curved_model`` (trained on a cylinder) in a
  :class:`~pioneer_push_predictor.learning.selection.ModelSelector`; per push the set whose
  contact model finds the contact most familiar predicts, with 0 or 3 OE experts.

Repeats: the pushes of one (query pose, action) differ only in the friction sampled for
the simulation, which no predictor sees, so with ``share_repeats`` (default) each
predictor predicts once per (query pose, action) — seeded as the first repeat — and that
prediction is scored against every repeat's outcome (the deterministic baseline and
oracle give the same numbers either way; the learned ones differ only by search seeds).

Calibration: every outcome also says whether the true final pose lies inside the kept
predictions' spread (:func:`~pioneer_push_predictor.evaluation.metrics.coverage`).

Every prediction is turned into a prediction of the true object frame
(:func:`~pioneer_push_predictor.evaluation.metrics.predicted_true_poses`) and scored
against the simulated final pose. Each (push, predictor) has its own seed, so the numbers
do not depend on ``workers``.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from pioneer_push_predictor import robot
from pioneer_push_predictor.camera import DepthNoise
from pioneer_push_predictor.evaluation.errors import EvaluationError
from pioneer_push_predictor.evaluation.metrics import coverage, pose_errors, predicted_true_poses
from pioneer_push_predictor.learning import (
    DEFAULT_BUDGET,
    PAPER_BUDGET,
    BaselinePredictor,
    PredictorBudget,
    PushModel,
    PushPredictor,
    load_model,
)
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.learning.selection import ModelSelector
from pioneer_push_predictor.sim import World, load_object
from pioneer_push_predictor.training.errors import TrainingError
from pioneer_push_predictor.training.pushes import (
    ACTION_SETS,
    STRAIGHT,
    PushRecord,
    cached_world,
    feasible_contacts,
    simulate_pushes,
)
from pioneer_push_predictor.training.shot import Shot, object_pose_on_ground, take_shot

#: The paper's predictors (SPEC §8) and the flat + curved ones (issue 8).
PAPER_PREDICTORS = ("baseline", "ro", "ro3oe", "ro5oe", "oracle")
FLAT_CURVED = {"ro_fc": 0, "ro3oe_fc": 3}
PREDICTORS = (*PAPER_PREDICTORS, *FLAT_CURVED)
ENV_CONTACTS = {"ro": 0, "ro3oe": 3, "ro5oe": 5}
#: Names of the model sets of the flat + curved predictors.
FLAT_CURVED_NAMES = ("flat", "curved")
#: Friction of the oracle's simulation: the mean of the training range (SPEC §8).
ORACLE_FRICTION = 0.25
#: Test object pose ``(x, y, yaw)`` and camera heading (rad): none of the training or
#: validation poses.
TEST_POSE = (1.1, 0.2, 0.2)
TEST_HEADING = 0.15
BUDGETS = {"default": DEFAULT_BUDGET, "paper": PAPER_BUDGET}
#: The paper's five simulated test objects (library names).
PAPER_OBJECTS = ("test_cube", "cuboid", "triangular_prism", "rounded_triangular_prism", "cylinder")


@dataclass(frozen=True)
class EvaluationSettings:
    """Everything that fixes an evaluation (stored as ``protocol`` in ``summary.json``)."""

    objects: tuple[str, ...] = PAPER_OBJECTS
    predictors: tuple[str, ...] = PAPER_PREDICTORS
    links: tuple[str, ...] = ("front", "side")
    query_poses: int = 50
    repeats: int = 4
    seed: int = 0
    budget: str = "default"
    friction_range: tuple[float, float] = (0.15, 0.35)
    test_pose: tuple[float, float, float] = TEST_POSE
    test_heading: float = TEST_HEADING
    models: tuple[str, ...] = field(default_factory=tuple)
    #: Multiplies the camera's depth noise σ_z for the test shots (1: as in training).
    noise_scale: float = 1.0
    #: Only the straight push of each link's action set (the paper's real-robot rows).
    linear_only: bool = False
    #: One prediction per (query pose, action), scored against every repeat (see above).
    share_repeats: bool = True
    #: Model trained on the curved object, for the ``*_fc`` predictors.
    curved_model: str = ""

    def __post_init__(self) -> None:
        if any(p in FLAT_CURVED for p in self.predictors) and not self.curved_model:
            msg = "the flat + curved predictors need a curved model (--curved-model)"
            raise EvaluationError(msg)
        if not self.noise_scale >= 0.0:
            msg = f"noise scale must be >= 0, got {self.noise_scale}"
            raise EvaluationError(msg)
        unknown = [p for p in self.predictors if p not in PREDICTORS]
        if unknown:
            msg = f"unknown predictor(s) {unknown}; choose from {', '.join(PREDICTORS)}"
            raise EvaluationError(msg)
        if self.budget not in BUDGETS:
            msg = f"unknown budget {self.budget!r}; choose from {', '.join(BUDGETS)}"
            raise EvaluationError(msg)
        if self.query_poses < 1 or self.repeats < 1:
            msg = "--query-poses and --repeats must be at least 1"
            raise EvaluationError(msg)


@dataclass(frozen=True)
class Outcome:
    """One (push, predictor, model) result: errors ``(k,)`` of the kept predictions, best
    first; ``time`` s of the prediction."""

    obj: str
    push: int
    link: str
    action: tuple[float, float, float]
    predictor: str
    train_pushes: int
    d_lin: np.ndarray
    d_ang: np.ndarray
    d_norm: np.ndarray
    time: float
    error: str = ""
    #: Calibration: true pose inside the predicted spread (position, yaw, both) and the
    #: spread's size (m); see :func:`~pioneer_push_predictor.evaluation.metrics.coverage`.
    covered_position: bool = False
    covered_yaw: bool = False
    covered: bool = False
    spread: float = float("nan")
    #: Flat + curved: the model set that predicted (``flat`` or ``curved``).
    model_set: str = ""


@dataclass(frozen=True)
class ObjectPushes:
    """An object's shot and its test pushes."""

    name: str
    spec_text: str
    shot: Shot
    pushes: tuple[PushRecord, ...]


def test_pushes(
    obj: str,
    model: PushModel,
    settings: EvaluationSettings,
    index: int,
    workers: int = 1,
    progress: bool = False,
) -> ObjectPushes:
    """The shot of ``obj`` and its test pushes (seeded by ``settings.seed`` and ``index``)."""
    spec = load_object(obj)
    world = World(
        spec, tuple(settings.friction_range), noise=DepthNoise(scale=settings.noise_scale)
    )
    gen = np.random.default_rng([settings.seed, index])
    x, y, yaw = settings.test_pose
    shot = take_shot(world, object_pose_on_ground(world, x, y, yaw), settings.test_heading, gen)
    contacts = {}
    for name in settings.links:
        link = robot.parse_link(name)
        if link not in model.contact_models:
            msg = f"the model has no contact model for the {name} link"
            raise EvaluationError(msg)
        contacts[link] = feasible_contacts(
            world,
            shot,
            model.contact_models[link],
            settings.query_poses,
            model.settings.query,
            workers,
            progress,
            gen,
        )
    actions = {lk: (STRAIGHT,) for lk in ACTION_SETS} if settings.linear_only else None
    pushes = simulate_pushes(
        world, 0, shot, contacts, settings.repeats, workers, progress, gen, actions
    )
    return ObjectPushes(spec.name, spec.text or "", shot, tuple(pushes))


_MODELS: dict[str, tuple[PushModel, int]] = {}


def _model(path: str) -> tuple[PushModel, int]:
    if path not in _MODELS:
        model = load_model(path)
        _MODELS[path] = (model, int(model.info.get("train_pushes", 0)))
    return _MODELS[path]


_SELECTORS: dict[tuple[str, str], ModelSelector] = {}


def _selector(flat: str, curved: str) -> ModelSelector:
    if (flat, curved) not in _SELECTORS:
        models = (_model(flat)[0], _model(curved)[0])
        _SELECTORS[(flat, curved)] = ModelSelector(models, FLAT_CURVED_NAMES)
    return _SELECTORS[(flat, curved)]


def _predict(job: tuple) -> list[Outcome]:
    """One prediction for the pushes ``members`` (``[(index, push), …]``) that share the
    predictor's input (link, link pose, action; the first one's seed), scored on each."""
    (obj_name, text, shot, members, predictor, model_path, curved, budget, seed, fr) = job
    push = members[0][1]
    a = push.action
    t0 = time.perf_counter()
    train_pushes = 0
    model_set = ""
    try:
        if predictor == "baseline":
            pred = BaselinePredictor().predict(
                a, link=push.link, link_pose=push.link_pose, true_object_pose=push.object_start
            )
            finals = predicted_true_poses(pred, push.object_start)
        elif predictor == "oracle":
            world = cached_world(text, obj_name, fr)
            result = world.push(
                push.robot_start,
                push.object_start,
                (a.linear_x, a.angular_z),
                a.duration,
                friction=ORACLE_FRICTION,
            )
            finals = result.object_poses[-1:]
        else:
            model, train_pushes = _model(model_path)
            gen = np.random.default_rng(seed)
            if predictor in FLAT_CURVED:
                selector = _selector(model_path, curved)
                choice = selector.choose(shot.features, push.link, push.link_pose, gen)
                model, model_set = selector.models[choice.index], choice.name
                k = FLAT_CURVED[predictor]
            else:
                k = ENV_CONTACTS[predictor]
            pred = PushPredictor(model, BUDGETS[budget]).predict(
                shot.features,
                a,
                link=push.link,
                link_pose=push.link_pose,
                num_env_contacts=k,
                rng=gen,
            )
            finals = predicted_true_poses(pred, push.object_start)
    except LearningError as err:
        nan = np.full(1, np.nan)
        dt = time.perf_counter() - t0
        return [
            Outcome(
                obj_name,
                i,
                p.link.value,
                tuple(a),
                predictor,
                train_pushes,
                nan,
                nan,
                nan,
                dt,
                str(err),
            )
            for i, p in members
        ]
    dt = time.perf_counter() - t0
    out = []
    for i, p in members:
        err = pose_errors(p.object_end, finals)
        cov = coverage(p.object_end, finals, p.object_start)
        out.append(
            Outcome(
                obj_name,
                i,
                p.link.value,
                tuple(a),
                predictor,
                train_pushes,
                err.d_lin,
                err.d_ang,
                err.d_norm,
                dt,
                "",
                cov.position,
                cov.yaw,
                cov.both,
                cov.spread,
                model_set,
            )
        )
    return out


def _groups(pushes: Sequence[PushRecord], share: bool) -> list[list[tuple[int, PushRecord]]]:
    """Pushes with the same predictor input (link, link pose, action), first index first."""
    if not share:
        return [[(i, p)] for i, p in enumerate(pushes)]
    groups: dict[tuple, list] = {}
    for i, p in enumerate(pushes):
        key = (p.link, p.link_pose.tobytes(), p.object_start.tobytes(), tuple(p.action))
        groups.setdefault(key, []).append((i, p))
    return list(groups.values())


def predict_all(
    objects: Sequence[ObjectPushes],
    settings: EvaluationSettings,
    model_paths: Sequence[str],
    workers: int = 1,
    progress: bool = False,
) -> list[Outcome]:
    """Every predictor (each learned one with every model) on every test push."""
    from tqdm import tqdm

    jobs = []
    for oi, op in enumerate(objects):
        for members in _groups(op.pushes, settings.share_repeats):
            pi = members[0][0]
            for ki, predictor in enumerate(settings.predictors):
                if predictor in ENV_CONTACTS:
                    paths = list(model_paths)
                elif predictor in FLAT_CURVED:
                    paths = list(model_paths[-1:])
                else:
                    paths = [""]
                for mi, path in enumerate(paths):
                    seed = [settings.seed, 7, oi, pi, ki, mi]
                    jobs.append(
                        (
                            op.name,
                            op.spec_text,
                            op.shot,
                            members,
                            predictor,
                            path,
                            settings.curved_model,
                            settings.budget,
                            seed,
                            tuple(settings.friction_range),
                        )
                    )
    bar = tqdm(total=len(jobs), desc="predictions", unit="pred", disable=not progress)
    out = []
    try:
        if workers == 1:
            for job in jobs:
                out.extend(_predict(job))
                bar.update()
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                for outcomes in pool.map(_predict, jobs, chunksize=2):
                    out.extend(outcomes)
                    bar.update()
    finally:
        bar.close()
    return out


def evaluate(
    settings: EvaluationSettings, workers: int = 1, progress: bool = False
) -> tuple[list[ObjectPushes], list[Outcome]]:
    """Generate the test pushes of every object and score every predictor on them."""
    learned = (*ENV_CONTACTS, *FLAT_CURVED)
    if not settings.models and any(p in learned for p in settings.predictors):
        msg = "the learned predictors need at least one model file"
        raise EvaluationError(msg)
    for path in (*settings.models, *([settings.curved_model] if settings.curved_model else [])):
        if not Path(path).exists():
            msg = f"model file {path} does not exist"
            raise EvaluationError(msg)
    # Query poses come from the first model's contact models (all models of one training
    # set share them: they are learned from the same shot).
    reference = _model(settings.models[0])[0] if settings.models else None
    if reference is None:
        from pioneer_push_predictor.training.model import default_model_path

        reference = _model(str(default_model_path()))[0]
    objects = []
    for i, obj in enumerate(settings.objects):
        try:
            objects.append(test_pushes(obj, reference, settings, i, workers, progress))
        except TrainingError as err:
            raise EvaluationError(str(err)) from err
    return objects, predict_all(objects, settings, list(settings.models), workers, progress)


def protocol_dict(settings: EvaluationSettings) -> dict:
    return asdict(settings)


def budget_dict(name: str) -> dict:
    budget: PredictorBudget = BUDGETS[name]
    return asdict(budget)
