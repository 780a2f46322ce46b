"""The paper's test protocol (§V-B) on any objects, for any predictors.

Per object: one camera shot (the object at :data:`TEST_POSE`, seen from
:data:`TEST_HEADING`), ``query_poses`` feasible contacts per link drawn from the query
density of the model's contact model on that shot, every action of the link's action set
``repeats`` times with friction sampled per rollout. Every predictor sees the same pushes:

- ``baseline``: paper §V-C (knows the true start pose);
- ``ro``, ``ro3oe``, ``ro5oe``: the model's product of experts with 0, 3, 5
  object–environment experts, from the shot's features and the push's link pose;
- ``oracle``: MuJoCo with the object's true shape and the mean friction (0.25) from the same
  start state (one prediction);
- ``ro_fc``, ``ro3oe_fc``: flat + curved: the last ``--model`` and the
  ``curved_model`` (trained on a cylinder) in a
  :class:`~pioneer_push_predictor.learning.selection.ModelSelector`; per push the set whose
  contact model finds the contact most familiar predicts, with 0 or 3 OE experts.

Actions: by default every action of the link's action set (the paper's five); with
``actions`` (``evaluate --actions V:W_DEG:T,...``) each link pushes with those of the actions
its trained range holds (:data:`~pioneer_push_predictor.learning.ACTION_RANGES`: the side
link only turns left), and a link whose range holds none of them is not used.

Repeats: the pushes of one (query pose, action) differ only in the friction sampled for
the simulation, which no predictor sees, so with ``share_repeats`` (default) each
predictor predicts once per (query pose, action) — seeded as the first repeat — and that
prediction is scored against every repeat's outcome (the deterministic baseline and
oracle give the same numbers either way; the learned ones differ only by search seeds).

Calibration: every outcome also says whether the true final pose lies inside the kept
predictions' spread (:func:`~pioneer_push_predictor.metrics.coverage`).

Every prediction is turned into a prediction of the true object frame
(:func:`~pioneer_push_predictor.metrics.predicted_true_poses`) and scored
against the simulated final pose. Each (push, predictor) has its own seed, so the numbers
do not depend on how the jobs are run (:class:`~pioneer_push_predictor.experiments.RunOptions`)
nor on the other predictors and models of the run: the seed holds the predictor's and the
model file's names, not their places in the lists.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from pioneer_push_predictor import robot
from pioneer_push_predictor.evaluation.errors import EvaluationError
from pioneer_push_predictor.experiments import (
    ACTION_SETS,
    ExperimentError,
    PushRecord,
    RunOptions,
    Shot,
    feasible_contacts,
    object_pose_on_ground,
    run_jobs,
    simulate_pushes,
    take_shot,
    worker_cache,
)
from pioneer_push_predictor.learning import (
    ACTION_RANGES,
    BUDGETS,
    STRAIGHT,
    Action,
    PredictorBudget,
    PushModel,
    PushPrediction,
    load_model,
    nearest_contact_index,
)
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.metrics import (
    PlanarMixture,
    coverage,
    planar_poses,
    pose_errors,
    predicted_true_poses,
    score_density,
)
from pioneer_push_predictor.predictors import (
    GroundTruth,
    Needs,
    Predictor,
    PredictorError,
    PredictorResources,
    PushQuery,
    predictor_names,
    predictor_spec,
)
from pioneer_push_predictor.predictors.physics import prior_of
from pioneer_push_predictor.rng import name_seed
from pioneer_push_predictor.sim import World, load_object
from pioneer_push_predictor.sim.errors import SimError
from pioneer_push_predictor.sim.hidden import (
    DEFAULT_FRICTION_RANGE,
    WorldKind,
    ranges_dict,
    resolve_world,
)

#: The default of ``--predictors``: the baseline, the learned predictors (0, 3, 5 environment
#: experts) and the oracle; the paper's own experts are ``ro_paper``, ``ro3oe_paper``,
#: ``ro5oe_paper``.
PAPER_PREDICTORS = ("baseline", "ro", "ro3oe", "ro5oe", "oracle")
#: Test object pose ``(x, y, yaw)`` and camera heading (rad): none of the training or
#: validation poses.
TEST_POSE = (1.1, 0.2, 0.2)
TEST_HEADING = 0.15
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
    friction_range: tuple[float, float] = DEFAULT_FRICTION_RANGE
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
    #: The world's hidden physics: ``nominal``, ``perturbed`` or a world file (``.yaml``);
    #: its ranges are written into the output.
    world: str = "nominal"
    #: The physics and hybrid ensembles' prior over the hidden physics: a world file whose
    #: ranges they draw from ("": their own, the perturbed world's).
    physics_prior: str = ""
    #: Actions ``(v m/s, ω rad/s, T s)`` to push with instead of the links' action sets
    #: (empty: the action sets); each link uses those its range holds (module docstring).
    actions: tuple[tuple[float, float, float], ...] = ()
    #: Learned predictors that run with every model of ``models`` (the training-size
    #: study); the others run with the last model only. None: every learned predictor.
    every_model: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        actions = tuple(tuple(float(x) for x in a) for a in self.actions)
        object.__setattr__(self, "actions", actions)
        if actions and self.linear_only:
            msg = "give either actions or linear_only, not both"
            raise EvaluationError(msg)
        for a in actions:
            if len(a) != 3 or not all(np.isfinite(a)) or a[0] <= 0.0 or a[2] <= 0.0:
                msg = f"an action needs a speed > 0, a turn rate and a duration > 0, got {a}"
                raise EvaluationError(msg)
            if not any(self.action_links(a)):
                ranges = "; ".join(
                    f"{lk}: {ACTION_RANGES[robot.parse_link(lk)].describe()}" for lk in self.links
                )
                msg = f"action {Action(*a).describe()} lies outside every link's range ({ranges})"
                raise EvaluationError(msg)
        unknown = [p for p in self.predictors if p not in predictor_names()]
        if unknown:
            msg = f"unknown predictor(s) {unknown}; choose from {', '.join(predictor_names())}"
            raise EvaluationError(msg)
        if self.needs(Needs.CURVED_MODEL) and not self.curved_model:
            msg = "the flat + curved predictors need a curved model (trained on a curved object)"
            raise EvaluationError(msg)
        if not self.noise_scale >= 0.0:
            msg = f"noise scale must be >= 0, got {self.noise_scale}"
            raise EvaluationError(msg)
        if self.budget not in BUDGETS:
            msg = f"unknown budget {self.budget!r}; choose from {', '.join(BUDGETS)}"
            raise EvaluationError(msg)
        if self.query_poses < 1 or self.repeats < 1:
            msg = "query poses and repeats must be at least 1"
            raise EvaluationError(msg)
        try:
            resolve_world(self.world)
        except SimError as err:
            raise EvaluationError(str(err)) from err
        if self.physics_prior:
            try:
                prior_of(self.physics_prior)
            except PredictorError as err:
                raise EvaluationError(str(err)) from err

    def action_links(self, action: Sequence[float]) -> list[str]:
        """The links whose range holds ``action``."""
        return [lk for lk in self.links if ACTION_RANGES[robot.parse_link(lk)].contains(action)]

    def link_actions(self) -> dict[robot.Link, tuple[Action, ...]] | None:
        """The actions each link pushes with (None: the links' action sets)."""
        if not self.actions:
            return None
        out: dict[robot.Link, tuple[Action, ...]] = {}
        for name in self.links:
            link = robot.parse_link(name)
            mine = tuple(Action(*a) for a in self.actions if name in self.action_links(a))
            if mine:
                out[link] = mine
        return out

    def needs(self, need: Needs) -> bool:
        """Does any of the predictors need ``need``?"""
        return any(need in predictor_spec(p).needs for p in self.predictors)


@dataclass(frozen=True)
class Outcome:
    """One (push, predictor, model) result: errors ``(k,)`` of the kept predictions, best
    first; ``time`` wall seconds of the prediction (with the worker's share of a loaded
    machine), ``cpu_time`` its CPU seconds in the worker."""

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
    cpu_time: float = float("nan")
    #: Calibration: true pose inside the predicted spread (position, yaw, both) and the
    #: spread's size (m); see :func:`~pioneer_push_predictor.metrics.coverage`.
    covered_position: bool = False
    covered_yaw: bool = False
    covered: bool = False
    spread: float = float("nan")
    #: Flat + curved: the model set that predicted (``flat`` or ``curved``).
    model_set: str = ""
    #: The predictive density's scores (:mod:`pioneer_push_predictor.metrics.density`).
    cover50: bool = False
    cover90: bool = False
    nll: float = float("nan")
    energy: float = float("nan")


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
    options: RunOptions | None = None,
) -> ObjectPushes:
    """The shot of ``obj`` and its test pushes (seeded by ``settings.seed`` and ``index``)."""
    spec = load_object(obj)
    physics = resolve_world(settings.world)
    noise = dataclasses.replace(physics.noise, scale=physics.noise.scale * settings.noise_scale)
    world = World(spec, _pair(settings.friction_range), noise=noise, world=physics)
    gen = np.random.default_rng([settings.seed, index])
    x, y, yaw = settings.test_pose
    pose = object_pose_on_ground(world, x, y, yaw)
    shot = take_shot(world, pose, settings.test_heading, gen)
    # The experimenter's choice of contacts does not depend on the world's camera: in the
    # perturbed world they come from a nominal shot of the same pose (the predictors see
    # only the perturbed one).
    contact_shot = shot
    if physics.kind is not WorldKind.NOMINAL:
        nominal = World(spec, _pair(settings.friction_range))
        contact_shot = take_shot(
            nominal, pose, settings.test_heading, np.random.default_rng([settings.seed, index, 1])
        )
    contacts = {}
    link_actions = settings.link_actions()
    for name in settings.links:
        link = robot.parse_link(name)
        if link_actions is not None and link not in link_actions:
            continue
        if link not in model.contact_models:
            msg = f"the model has no contact model for the {name} link"
            raise EvaluationError(msg)
        contacts[link] = feasible_contacts(
            world,
            contact_shot,
            model.contact_models[link],
            settings.query_poses,
            model.settings.query,
            options,
            gen,
        )
    actions = {lk: (STRAIGHT,) for lk in ACTION_SETS} if settings.linear_only else link_actions
    pushes = simulate_pushes(world, 0, shot, contacts, settings.repeats, options, gen, actions)
    return ObjectPushes(spec.name, spec.text or "", shot, tuple(pushes))


def _pair(values: Sequence[float]) -> tuple[float, float]:
    """``(lo, hi)`` of a friction range given as any sequence of two."""
    lo, hi = values
    return (lo, hi)


def _model(path: str) -> PushModel:
    """A model file, loaded once per worker."""
    return worker_cache(("model", path), lambda: load_model(path))


def _train_pushes(path: str) -> int:
    return int(_model(path).info.get("train_pushes", 0)) if path else 0


def _predictor(job: PredictionJob) -> Predictor:
    """The job's predictor, built once per worker and (predictor, models, budget)."""

    def build() -> Predictor:
        spec = predictor_spec(job.predictor)
        resources = PredictorResources(
            model=_model(job.model_path) if Needs.MODEL in spec.needs else None,
            curved_model=(
                _model(job.curved_model_path) if Needs.CURVED_MODEL in spec.needs else None
            ),
            budget=BUDGETS[job.budget],
            friction_range=job.friction_range,
            sim_prior=job.physics_prior,
        )
        return spec.build(resources)

    key = ("predictor", job.predictor, job.model_path, job.curved_model_path, job.budget,
           job.physics_prior)  # fmt: skip
    return worker_cache(key, build)


@dataclass(frozen=True)
class PredictionJob:
    """One prediction for the pushes ``members`` (``(index, push)`` pairs) that share the
    predictor's input (link, link pose, action; seeded as the first one), scored on each.
    ``model_path`` is "" for predictors without a model."""

    obj: str
    object_text: str
    shot: Shot
    members: tuple[tuple[int, PushRecord], ...]
    predictor: str
    model_path: str
    curved_model_path: str
    budget: str
    seed: tuple[int, ...]
    friction_range: tuple[float, float]
    world: str = "nominal"
    #: The physics and hybrid ensembles' prior: a world file ("": the perturbed world's).
    physics_prior: str = ""
    #: An error-budget variant (:data:`VARIANTS`): "" as evaluated, "perception": the true
    #: object frame and centre, "contact": the feature the link's face centre touches.
    variant: str = ""


#: Error-budget variants of a prediction (see :class:`PredictionJob`).
VARIANTS = ("", "perception", "contact")


def predict_job(job: PredictionJob) -> PushPrediction:
    """The prediction of one :class:`PredictionJob` (for its first push)."""
    push = job.members[0][1]
    features = job.shot.features
    extra: dict = {}
    if job.variant == "perception":
        features = replace(features, object_pose=push.object_start.copy())
        extra["object_centre"] = push.object_start[:3].copy()
    elif job.variant == "contact":
        extra["contact_index"] = nearest_contact_index(features, push.link_pose, push.link)
    elif job.variant:
        msg = f"unknown error-budget variant {job.variant!r}; choose from {VARIANTS}"
        raise EvaluationError(msg)
    query = PushQuery(
        features, push.link, push.link_pose, push.action, robot_pose=push.robot_start,
        camera_pose=job.shot.camera_pose, **extra,
    )  # fmt: skip
    truth = GroundTruth(push.object_start, job.object_text, job.obj, job.friction_range, job.world)
    return _predictor(job).predict(query, np.random.default_rng(list(job.seed)), truth)


def score_job(job: PredictionJob) -> list[Outcome]:
    """Run one :class:`PredictionJob` and score it on each of its pushes."""
    push = job.members[0][1]
    a = push.action
    t0, c0 = time.perf_counter(), time.process_time()
    train_pushes = _train_pushes(job.model_path)
    common: dict[str, Any] = {"obj": job.obj, "action": tuple(a), "predictor": job.predictor,
                              "train_pushes": train_pushes}  # fmt: skip
    try:
        pred = predict_job(job)
    except (LearningError, PredictorError) as err:
        nan = np.full(1, np.nan)
        dt = time.perf_counter() - t0
        return [
            Outcome(
                **common,
                push=i,
                link=p.link.value,
                d_lin=nan,
                d_ang=nan,
                d_norm=nan,
                time=dt,
                error=str(err),
            )
            for i, p in job.members
        ]
    finals = predicted_true_poses(pred, push.object_start)
    dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    density = PlanarMixture.from_predictions(
        planar_poses(finals), pred.log_likelihoods, pred.covariances, pred.density_tail
    )
    out = []
    for i, p in job.members:
        errors = pose_errors(p.object_end, finals)
        cov = coverage(p.object_end, finals, p.object_start)
        dens = score_density(
            density, planar_poses(p.object_end)[0], rng=np.random.default_rng([*job.seed, i])
        )
        out.append(
            Outcome(
                **common,
                push=i,
                link=p.link.value,
                d_lin=errors.d_lin,
                d_ang=errors.d_ang,
                d_norm=errors.d_norm,
                time=dt,
                cpu_time=cpu,
                covered_position=cov.position,
                covered_yaw=cov.yaw,
                covered=cov.both,
                spread=cov.spread,
                model_set=pred.notes.get("model_set", ""),
                cover50=dens.cover50,
                cover90=dens.cover90,
                nll=dens.nll,
                energy=dens.energy,
            )
        )
    return out


def prediction_groups(
    pushes: Sequence[PushRecord], share: bool
) -> list[list[tuple[int, PushRecord]]]:
    """Pushes with the same predictor input (link, link pose, action), first index first."""
    if not share:
        return [[(i, p)] for i, p in enumerate(pushes)]
    groups: dict[tuple, list] = {}
    for i, p in enumerate(pushes):
        key = (p.link, p.link_pose.tobytes(), p.object_start.tobytes(), tuple(p.action))
        groups.setdefault(key, []).append((i, p))
    return list(groups.values())


def prediction_jobs(
    objects: Sequence[ObjectPushes], settings: EvaluationSettings, model_paths: Sequence[str]
) -> list[PredictionJob]:
    """One job per (push group, predictor, model): every learned predictor with every
    model (or those of ``settings.every_model``; the others with the last), the flat +
    curved ones with the last, the others without a model."""
    jobs = []
    for oi, op in enumerate(objects):
        for members in prediction_groups(op.pushes, settings.share_repeats):
            pi = members[0][0]
            for predictor in settings.predictors:
                needs = predictor_spec(predictor).needs
                every = settings.every_model is None or predictor in settings.every_model
                if Needs.CURVED_MODEL in needs or (Needs.MODEL in needs and not every):
                    paths = list(model_paths[-1:])
                elif Needs.MODEL in needs:
                    paths = list(model_paths)
                else:
                    paths = [""]
                for path in paths:
                    jobs.append(
                        PredictionJob(
                            op.name,
                            op.spec_text,
                            op.shot,
                            tuple(members),
                            predictor,
                            path,
                            settings.curved_model if Needs.CURVED_MODEL in needs else "",
                            settings.budget,
                            (
                                settings.seed,
                                7,
                                oi,
                                pi,
                                name_seed(predictor),
                                name_seed(Path(path).name),
                            ),
                            _pair(settings.friction_range),
                            settings.world,
                            settings.physics_prior,
                        )
                    )
    return jobs


def predict_all(
    objects: Sequence[ObjectPushes],
    settings: EvaluationSettings,
    model_paths: Sequence[str],
    options: RunOptions | None = None,
) -> list[Outcome]:
    """Every predictor (each learned one with every model) on every test push."""
    jobs = prediction_jobs(objects, settings, model_paths)
    outcomes = run_jobs(score_job, jobs, options, "predictions", "pred", chunksize=2)
    return [o for group in outcomes for o in group]


def all_test_pushes(
    settings: EvaluationSettings, options: RunOptions | None = None
) -> list[ObjectPushes]:
    """The shot and test pushes of every object of ``settings``."""
    if not settings.models and settings.needs(Needs.MODEL):
        msg = "the learned predictors need at least one model file"
        raise EvaluationError(msg)
    for path in (*settings.models, *([settings.curved_model] if settings.curved_model else [])):
        if not Path(path).exists():
            msg = f"model file {path} does not exist"
            raise EvaluationError(msg)
    # Rows are per (object, predictor, training pushes): two models of one size would be
    # averaged into one row without a word.
    sizes: dict[int, str] = {}
    for path in settings.models:
        n = _train_pushes(path)
        if n in sizes and Path(sizes[n]).resolve() != Path(path).resolve():
            msg = (
                f"models {sizes[n]} and {path} both have {n} training pushes: evaluate keeps "
                "one row per training-set size, so compare them in separate runs"
            )
            raise EvaluationError(msg)
        sizes[n] = path
    # Query poses come from the first model's contact models (all models of one training
    # set share them: they are learned from the same shot).
    reference = _model(settings.models[0]) if settings.models else None
    if reference is None:
        from pioneer_push_predictor.config import shipped_model_path

        reference = _model(str(shipped_model_path()))
    objects = []
    for i, obj in enumerate(settings.objects):
        try:
            objects.append(test_pushes(obj, reference, settings, i, options))
        except ExperimentError as err:
            raise EvaluationError(str(err)) from err
    return objects


def evaluate(
    settings: EvaluationSettings, options: RunOptions | None = None
) -> tuple[list[ObjectPushes], list[Outcome]]:
    """Generate the test pushes of every object and score every predictor on them."""
    objects = all_test_pushes(settings, options)
    return objects, predict_all(objects, settings, list(settings.models), options)


def protocol_dict(settings: EvaluationSettings) -> dict:
    """The settings, and the world's hidden-physics ranges (fixed in the code, recorded)."""
    return {**asdict(settings), "world_physics": ranges_dict(settings.world)}


def budget_dict(name: str) -> dict:
    budget: PredictorBudget = BUDGETS[name]
    return asdict(budget)
