"""Bandwidths and the density calibration, tuned on the validation set only (the paper's
"model selection"; the test objects are never seen).

The motion models' bandwidths (:class:`~pioneer_push_predictor.learning.MotionBandwidths`)
do not change the stored kernels, so each candidate is the trained model with other
bandwidths (:func:`~pioneer_push_predictor.learning.with_bandwidths`), no retraining.
:func:`tune_model` does three things in turn:

1. **Paper profile** (the ``*_paper`` predictors): one pass of coordinate descent over
   :data:`GRID` from the model's bandwidths, scored by RO+3OE's mean ``d_norm`` (over the
   kept predictions) on the validation pushes.
2. **Context profile** (the improved predictors): the same over :data:`CONTEXT_GRID` (the
   context bandwidths and the familiarity scale) and then :data:`GRID`, from the paper
   profile's result with the default context bandwidths, scored by the improved RO+3OE on
   the validation pushes *and* the validation shapes' pushes (so that the improved
   experts are chosen for new shapes, not only for the cube).
3. **Density calibration**: with the chosen context profile, the improved RO+3OE predicts
   the validation pushes once more and the pushes of the validation shapes
   (:mod:`~pioneer_push_predictor.experiments.shapes`: how wrong the models are on a new
   shape), and the calibration ``(scale, σ_xy, σ_yaw)`` of
   :mod:`~pioneer_push_predictor.learning.calibration` is fitted by minimising the mean
   negative log density of the true final ``(x, y, yaw)``
   (:func:`~pioneer_push_predictor.training.calibrate.fit_calibration`).

Validation predictions run as jobs (:func:`~pioneer_push_predictor.experiments.run_jobs`),
each with its own seed, so the result does not depend on the number of workers.
Contact-model bandwidths (which shape the query density) are not tuned.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from pioneer_push_predictor.experiments import (
    PushRecord,
    RunOptions,
    ShapePushes,
    Shot,
    run_jobs,
    shape_pushes,
    worker_cache,
)
from pioneer_push_predictor.experiments.trainset import PushSet, load_push_set, select_pushes
from pioneer_push_predictor.learning import (
    CONTEXT_BANDWIDTHS,
    DensityCalibration,
    ModelSettings,
    MotionBandwidths,
    PredictorBudget,
    PushModel,
    load_model,
    save_model,
    with_bandwidths,
)
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.metrics import planar_poses, pose_errors, predicted_true_poses
from pioneer_push_predictor.predictors import (
    PredictorError,
    PredictorResources,
    PushQuery,
    build_predictor,
)
from pioneer_push_predictor.training.errors import TrainingError

#: Candidate values per bandwidth of the paper profile (SI units; κ dimensionless).
GRID: dict[str, tuple[float, ...]] = {
    "motion_sigma_p": (0.005, 0.01, 0.02, 0.04),
    "motion_kappa": (100.0, 300.0, 1000.0, 3000.0),
    "contact_sigma_p": (0.005, 0.01, 0.02, 0.04),
    "contact_kappa": (25.0, 100.0, 400.0),
    "curvature_factor": (0.5, 1.0, 2.0),
}
#: The context bandwidths' grid (m; the familiarity scale in nats, 0 = off); the context
#: profile descends over it, then :data:`GRID`.
CONTEXT_GRID: dict[str, tuple[float, ...]] = {
    "object_sigma": (0.005, 0.01, 0.02, 0.03, 0.04),
    "push_sigma": (0.01, 0.02, 0.04, 0.08),
    "familiarity_scale": (0.0, 1.0, 3.0, 10.0),
}
#: The budget used while tuning (small: the ranking of bandwidths is what matters).
TUNING_BUDGET = PredictorBudget(candidates=30, samples_per_candidate=20, iterations=20)


def _candidate(model_path: str, bandwidths: MotionBandwidths, predictor: str = "ro3oe"):
    """The predictor that scores ``bandwidths``: the improved ``predictor`` (RO+3OE or RO)
    when they use a context (with an uncalibrated density), else the paper's RO+3OE; built
    once per worker."""

    def build():
        model = worker_cache(("model", model_path), lambda: load_model(model_path))
        resources = PredictorResources(budget=TUNING_BUDGET)
        if bandwidths.uses_context:
            settings = replace(
                model.settings,
                motion=replace(model.settings.motion, context_bandwidths=bandwidths),
                calibration=DensityCalibration(),
                ro_calibration=None,
            )
            return build_predictor(
                predictor, replace(resources, model=replace(model, settings=settings))
            )
        return build_predictor(
            "ro3oe_paper", replace(resources, model=with_bandwidths(model, bandwidths))
        )

    return worker_cache(("candidate", model_path, bandwidths, predictor), build)


@dataclass(frozen=True)
class ValidationResult:
    """The kept predictions' ``d_norm`` ``(k,)``; with a density, the planar truth ``(3,)``,
    predicted ``(k, 3)`` (true frame), log-likelihoods and (uncalibrated) covariances, and
    the check's distance (m; None without one)."""

    row: int
    d_norm: np.ndarray | None
    truth: np.ndarray | None = None
    means: np.ndarray | None = None
    log_likelihoods: np.ndarray | None = None
    laplace: np.ndarray | None = None
    deficit: float = 0.0
    model_set: str = ""
    check: float | None = None


def _score(predictor, query: PushQuery, start, end, row: int, rng) -> ValidationResult:
    try:
        pred = predictor.predict(query, rng)
    except (LearningError, PredictorError):
        return ValidationResult(row, None)
    finals = predicted_true_poses(pred, start)
    err = pose_errors(end, finals)
    if pred.covariances is None:
        return ValidationResult(row, err.d_norm)
    return ValidationResult(row, err.d_norm, planar_poses(end)[0], planar_poses(finals),
                            pred.log_likelihoods, pred.covariances,
                            pred.familiarity_deficit or 0.0,
                            pred.notes.get("model_set", ""), pred.check_distance)  # fmt: skip


@dataclass(frozen=True)
class ValidationJob:
    """Predict validation push ``row`` with the predictor ``candidate()`` returns: a
    module-level function with its arguments bound (``functools.partial``, so the job
    pickles for worker processes), e.g. :func:`_candidate`, that builds it once per worker."""

    candidate: Callable[[], Any]
    validation_path: str
    row: int
    seed: int


def predict_validation(job: ValidationJob) -> ValidationResult:
    """Run one :class:`ValidationJob` (module-level, for worker processes)."""
    return score_validation_push(job.candidate, job.validation_path, job.row, job.seed)


def score_validation_push(
    candidate, validation_path: str, row: int, seed: int
) -> ValidationResult:
    """Score the predictor ``candidate()`` builds on push ``row`` of the validation set at
    ``validation_path`` (read once per worker), with the generator seeded ``(seed, row)``."""
    validation = worker_cache(
        ("validation", validation_path), lambda: load_push_set(validation_path)
    )
    push = validation.training_pushes([row])[0]
    a = validation.arrays
    query = PushQuery(push.features, push.link, push.link_pose, push.action)
    return _score(candidate(), query, a["object_start"][row], a["object_end"][row], row,
                  np.random.default_rng([seed, row]))  # fmt: skip


@dataclass(frozen=True)
class ShapeJob:
    """Predict one push of a validation shape (for the density calibration)."""

    model_path: str
    bandwidths: MotionBandwidths
    shot: Shot
    push: PushRecord
    row: int
    seed: int
    predictor: str = "ro3oe"


def predict_shape(job: ShapeJob) -> ValidationResult:
    """Run one :class:`ShapeJob` (module-level, for worker processes)."""
    p = job.push
    query = PushQuery(job.shot.features, p.link, p.link_pose, p.action, robot_pose=p.robot_start)
    candidate = _candidate(job.model_path, job.bandwidths, job.predictor)
    return _score(candidate, query, p.object_start,
                  p.object_end, job.row,
                  np.random.default_rng([job.seed, 13, job.row]))  # fmt: skip


def _summary(results: Sequence[ValidationResult]) -> dict:
    ok = [r for r in results if r.d_norm is not None]
    if not ok:
        return {"d_norm_mean": float("inf"), "best_d_norm_mean": float("inf"),
                "failed": len(results)}  # fmt: skip
    return {
        "d_norm_mean": float(np.mean([r.d_norm.mean() for r in ok])),
        "best_d_norm_mean": float(np.mean([r.d_norm[0] for r in ok])),
        "failed": len(results) - len(ok),
    }


@dataclass(frozen=True)
class TuningResult:
    """The chosen bandwidths, the validation score of every candidate tried (in order)."""

    chosen: MotionBandwidths
    start: MotionBandwidths
    trials: tuple[dict, ...]
    predictor: str
    validation_pushes: int

    def to_dict(self) -> dict:
        return {
            "chosen": asdict(self.chosen),
            "start": asdict(self.start),
            "predictor": self.predictor,
            "validation_pushes": self.validation_pushes,
            "budget": asdict(TUNING_BUDGET),
            "trials": list(self.trials),
        }


class _Validation:
    """Scores bandwidths on fixed validation rows, each candidate once."""

    def __init__(
        self, model_path: str, validation: PushSet, rows, seed: int, options,
        shapes: Sequence[ShapePushes] = (),
    ) -> None:  # fmt: skip
        self.model_path = model_path
        self.validation_path = str(validation.path)
        self.rows = [int(i) for i in rows]
        self.seed = seed
        self.options = options
        self.shapes = tuple(shapes)

    def results(self, bandwidths: MotionBandwidths, predictor: str = "ro3oe"):
        candidate = partial(_candidate, self.model_path, bandwidths, predictor)
        jobs = [ValidationJob(candidate, self.validation_path, i, self.seed) for i in self.rows]
        return run_jobs(predict_validation, jobs, self.options, "validation", "push")

    def shape_results(self, bandwidths: MotionBandwidths, predictor: str = "ro3oe"):
        jobs = [
            ShapeJob(self.model_path, bandwidths, sp.shot, push, 1000 * i + j, self.seed,
                     predictor)
            for i, sp in enumerate(self.shapes) for j, push in enumerate(sp.pushes)
        ]  # fmt: skip
        return run_jobs(predict_shape, jobs, self.options, "validation shapes", "push")

    def score(self, bandwidths: MotionBandwidths, with_shapes: bool = False) -> dict:
        """Mean d_norm on the validation rows (and, ``with_shapes``, the shapes' pushes)."""
        results = self.results(bandwidths)
        if with_shapes and self.shapes:
            results = [*results, *self.shape_results(bandwidths)]
        return _summary(results)


def _descend(
    val: _Validation,
    start: MotionBandwidths,
    grid: dict[str, Sequence[float]],
    progress: bool,
    with_shapes: bool = False,
) -> tuple[MotionBandwidths, list[dict]]:
    from tqdm import tqdm

    current = start
    trials: list[dict] = []
    scores: dict[tuple, dict] = {}
    bar = tqdm(total=sum(len(v) for v in grid.values()), desc="tuning", unit="trial",
               disable=not progress, leave=False)  # fmt: skip
    try:
        for name, values in grid.items():
            best_value, best_score = getattr(current, name), None
            for value in values:
                candidate = replace(current, **{name: float(value)})
                key = tuple(asdict(candidate).values())
                if key not in scores:
                    scores[key] = val.score(candidate, with_shapes)
                    trials.append({"bandwidths": asdict(candidate), **scores[key]})
                score = scores[key]["d_norm_mean"]
                if best_score is None or score < best_score:
                    best_value, best_score = float(value), score
                bar.update()
            current = replace(current, **{name: best_value})
    finally:
        bar.close()
    return current, trials


@contextmanager
def _validation_run(
    model: PushModel,
    validation: PushSet,
    max_pushes: int,
    seed: int,
    options: RunOptions,
    shapes: Sequence[ShapePushes] = (),
) -> Iterator[_Validation]:
    """A :class:`_Validation` of ``model`` (saved to a temporary file for the workers) on at
    most ``max_pushes`` validation pushes and the ``shapes``' pushes."""
    rows = select_pushes(validation, max_pushes, seed)
    with tempfile.TemporaryDirectory() as tmp:
        path = str(save_model(model, Path(tmp) / "model.npz"))
        yield _Validation(path, validation, rows, seed, options, shapes)


def tune_bandwidths(
    model: PushModel,
    validation: PushSet,
    max_pushes: int = 200,
    seed: int = 0,
    grid: dict[str, Sequence[float]] | None = None,
    options: RunOptions | None = None,
    start: MotionBandwidths | None = None,
) -> TuningResult:
    """Coordinate descent over ``grid`` (default :data:`GRID`) from ``start`` (default the
    model's paper profile) on (at most ``max_pushes``) validation pushes."""
    options = options or RunOptions()
    start = start or model.settings.motion.bandwidths
    with _validation_run(model, validation, max_pushes, seed, options) as val:
        chosen, trials = _descend(val, start, grid or GRID, options.progress)
    name = "ro3oe" if start.uses_context else "ro3oe_paper"
    return TuningResult(chosen, start, tuple(trials), name, len(val.rows))


def adopt_tuning(model: PushModel, tuned: PushModel) -> PushModel:
    """``model`` with ``tuned``'s bandwidth profiles and density calibration (e.g. the
    100- and 200-push models of the study, with the shipped model's tuning)."""
    out = with_bandwidths(model, tuned.settings.motion.bandwidths)
    settings = replace(
        out.settings,
        motion=replace(out.settings.motion,
                       context_bandwidths=tuned.settings.motion.context_bandwidths),
        calibration=tuned.settings.calibration,
        ro_calibration=tuned.settings.ro_calibration,
    )  # fmt: skip
    return replace(out, settings=settings)


def _calibrate(
    val: _Validation, context: MotionBandwidths, predictor: str = "ro3oe"
) -> tuple[DensityCalibration, dict]:
    """The density calibration of the improved ``predictor`` (``ro3oe``: the model's
    ``calibration``; ``ro``: its ``ro_calibration``) with bandwidths ``context``, fitted on
    ``val``'s validation pushes and shape pushes, and its record."""
    from pioneer_push_predictor.training.calibrate import fit_calibration

    results = [r for r in val.results(context, predictor) if r.d_norm is not None]
    shape_results = [r for r in val.shape_results(context, predictor) if r.d_norm is not None]
    both = results + shape_results
    calibration, fit = fit_calibration(
        [r.truth for r in both], [r.means for r in both],
        [r.log_likelihoods for r in both], [r.laplace for r in both],
        [r.deficit for r in both], checks=[r.check for r in both],
    )  # fmt: skip
    fit["predictor"] = predictor
    fit["validation_pushes"] = len(results)
    fit["shape_pushes"] = {sp.name: len(sp.pushes) for sp in val.shapes}
    fit["shape_d_norm_mean"] = _summary(shape_results)["d_norm_mean"]
    return calibration, fit


def recalibrate_model(
    model: PushModel,
    validation: PushSet,
    max_pushes: int = 200,
    seed: int = 0,
    options: RunOptions | None = None,
    shapes: Sequence[ShapePushes] | None = None,
    predictor: str = "ro3oe",
) -> tuple[PushModel, dict]:
    """``model`` (already tuned) with the density calibration of the improved ``predictor``
    (``ro3oe``: ``calibration``, ``ro``: ``ro_calibration``) fitted again, on the same
    pushes as :func:`tune_model` fits it (same ``max_pushes``, ``seed`` and ``shapes``),
    and the calibration's record: what :func:`tune_model` would give when only the
    calibration changed (the bandwidths do not depend on it). The widening at untrained
    actions is kept as it was; it is relative to the rest of the calibration, so fit it
    again afterwards (:func:`~pioneer_push_predictor.training.actions.calibrate_untrained_actions`,
    ``scripts/recalibrate.py --actions``)."""
    options = options or RunOptions()
    if shapes is None:
        shapes = shape_pushes(model, seed=seed, options=options)
    with _validation_run(model, validation, max_pushes, seed, options, shapes) as val:
        calibration, fit = _calibrate(val, model.settings.motion.context_bandwidths, predictor)
    old = model.settings.calibration_for(env_contacts(predictor))
    calibration = replace(
        calibration,
        untrained_action_factor=old.untrained_action_factor,
        untrained_travel_exponent=old.untrained_travel_exponent,
    )
    tuned = replace(model, settings=with_calibration(model.settings, predictor, calibration))
    return tuned, {"chosen": asdict(calibration), **fit}


#: The improved predictors that have a density calibration of their own, by OE experts.
CALIBRATED = {"ro3oe": 3, "ro": 0}


def env_contacts(predictor: str) -> int:
    """The OE experts of an improved predictor with a calibration of its own
    (:data:`CALIBRATED`); :class:`TrainingError` for any other name."""
    if predictor not in CALIBRATED:
        msg = f"no density calibration of its own for {predictor!r}; one of {sorted(CALIBRATED)}"
        raise TrainingError(msg)
    return CALIBRATED[predictor]


def with_calibration(
    settings: ModelSettings, predictor: str, calibration: DensityCalibration
) -> ModelSettings:
    """``settings`` with ``calibration`` as the improved ``predictor``'s (``ro3oe``:
    ``calibration``, shared by RO+5OE and by RO without its own; ``ro``:
    ``ro_calibration``)."""
    if env_contacts(predictor) == 0:
        return replace(settings, ro_calibration=calibration)
    return replace(settings, calibration=calibration)


def tune_model(
    model: PushModel,
    validation: PushSet,
    max_pushes: int = 200,
    seed: int = 0,
    options: RunOptions | None = None,
    shapes: Sequence[ShapePushes] | None = None,
) -> tuple[PushModel, dict]:
    """Paper profile, context profile and density calibration (module docstring): the
    tuned model and a record of every trial. ``shapes``: pushes of the validation shapes
    (:func:`~pioneer_push_predictor.experiments.shape_pushes`; None: made here with the
    model's contact models) that the calibration is fitted on beside the validation set."""
    options = options or RunOptions()
    if shapes is None:
        shapes = shape_pushes(model, seed=seed, options=options)
    with _validation_run(model, validation, max_pushes, seed, options, shapes) as val:
        paper, paper_trials = _descend(val, model.settings.motion.bandwidths, GRID,
                                       options.progress)  # fmt: skip
        # The improved profile starts from the paper's kernels with the contexts and the
        # kernels' local trend switched on (the trend's ridge is not on the grid).
        ctx_start = replace(
            paper,
            object_sigma=CONTEXT_BANDWIDTHS.object_sigma,
            push_sigma=CONTEXT_BANDWIDTHS.push_sigma,
            trend_ridge=CONTEXT_BANDWIDTHS.trend_ridge,
        )
        context, context_trials = _descend(
            val, ctx_start, {**CONTEXT_GRID, **GRID}, options.progress, with_shapes=True
        )
        calibration, fit = _calibrate(val, context)
    tuned = with_bandwidths(model, paper)
    settings = replace(
        tuned.settings,
        motion=replace(tuned.settings.motion, context_bandwidths=context),
        calibration=calibration,
    )
    tuned = replace(tuned, settings=settings)
    record = {
        "validation": str(validation.path),
        "validation_pushes": len(val.rows),
        "budget": asdict(TUNING_BUDGET),
        "paper": {"predictor": "ro3oe_paper", "start": asdict(model.settings.motion.bandwidths),
                  "chosen": asdict(paper), "trials": paper_trials},
        "context": {"predictor": "ro3oe", "start": asdict(ctx_start), "chosen": asdict(context),
                    "trials": context_trials},
        "calibration": {"chosen": asdict(calibration), **fit},
    }  # fmt: skip
    return tuned, record
