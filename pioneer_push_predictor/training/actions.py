"""Action-conditioned motion models from a training set over an action range, and their
action bandwidths tuned on a validation set over the same range (never on test objects).

:func:`add_action_models` learns one
:class:`~pioneer_push_predictor.learning.ActionMotionModel` per (link, kind) from a push set
whose actions were drawn from ranges (``pioneer-push collect --training-set
--action-range``) with the model's own contact models, object–environment model and
settings, and adds them to the model beside its discrete (paper) motion models: an action
trained exactly is still predicted by its discrete model, any other action inside the range
by the action-conditioned one (:func:`~pioneer_push_predictor.learning.find_motion_model`).

:func:`tune_action_bandwidths` is one pass of coordinate descent over :data:`ACTION_GRID`
(the :class:`~pioneer_push_predictor.learning.ActionBandwidths`), scored — as the other
bandwidths (:mod:`~pioneer_push_predictor.training.tune`) — by the improved RO+3OE's mean
``d_norm`` over the kept predictions of validation pushes, with the tuning budget. The
contact and motion bandwidths stay those of the model's profiles.

:func:`calibrate_untrained_actions` then fits how much wider the density is at untrained
actions, on the same kind of validation pushes
(:func:`~pioneer_push_predictor.training.calibrate.fit_action_scaling`).
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from dataclasses import asdict, replace
from functools import partial
from pathlib import Path

import numpy as np

from pioneer_push_predictor import robot
from pioneer_push_predictor.experiments import RunOptions, run_jobs, worker_cache
from pioneer_push_predictor.experiments.trainset import PushSet, select_pushes
from pioneer_push_predictor.learning import (
    ActionBandwidths,
    ActionRange,
    DensityCalibration,
    MotionKind,
    PushModel,
    action_models,
    discrete_models,
    load_model,
    save_model,
    train_action_motion_models,
    trained_exactly,
    with_action_bandwidths,
    with_known_supports,
)
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.predictors import PredictorResources, build_predictor
from pioneer_push_predictor.training.errors import TrainingError
from pioneer_push_predictor.training.tune import (
    TUNING_BUDGET,
    ValidationJob,
    ValidationResult,
    _descend,
    _summary,
    env_contacts,
    predict_validation,
    with_calibration,
)

#: Candidate values of the action bandwidths (α dimensionless, σ_d and σ_v of log ratios,
#: σ_θ in rad; 0 drops a term).
ACTION_GRID: dict[str, tuple[float, ...]] = {
    "scaling": (0.0, 0.5, 1.0),
    "travel_sigma": (0.1, 0.2, 0.4, 0.8),
    "turn_sigma": (0.05, 0.1, 0.2, 0.4),
    "speed_sigma": (0.25, 0.5, 1.0, 0.0),
}
#: Validation pushes the density's widening at untrained actions is fitted on.
ACTION_DENSITY_PUSHES = 400


def plan_ranges(push_set: PushSet) -> dict[robot.Link, ActionRange] | None:
    """The action ranges recorded with a push set (its ``.json`` plan), None when absent."""
    import json

    summary = push_set.path.with_suffix(".json")
    if not summary.exists():
        return None
    plan = json.loads(summary.read_text(encoding="utf-8")).get("plan") or {}
    if not plan.get("actions_per_contact"):
        return None
    from pioneer_push_predictor.learning import ACTION_RANGES

    out = {}
    for name in plan.get("links", ()):
        link = robot.parse_link(name)
        given = (plan.get("action_ranges") or {}).get(link.value)
        out[link] = (
            ActionRange(**{k: tuple(v) for k, v in given.items()})
            if given
            else ACTION_RANGES[link]
        )
    return out


def add_action_models(
    model: PushModel,
    push_set: PushSet,
    max_pushes: int | None = None,
    seed: int = 0,
    ranges: dict[robot.Link, ActionRange] | None = None,
    bandwidths: ActionBandwidths | None = None,
) -> PushModel:
    """``model`` with action-conditioned motion models learned from (at most
    ``max_pushes`` of) ``push_set`` (module docstring) in addition to its own; previous
    action-conditioned models are replaced. ``ranges``: the range each link answers
    (default: the push set's plan, else the smallest holding its pushes)."""
    rows = select_pushes(push_set, max_pushes, seed)
    pushes = push_set.training_pushes(rows)
    ranges = ranges if ranges is not None else plan_ranges(push_set)
    s = model.settings
    try:
        trained = train_action_motion_models(
            pushes, model.contact_models, model.environment_model, s.motion, s.contact, s.query,
            np.random.default_rng([seed, 15]), ranges, bandwidths,
        )  # fmt: skip
    except LearningError as err:
        msg = f"training action-conditioned motion models on {push_set.path} failed: {err}"
        raise TrainingError(msg) from err
    kept = discrete_models(model.motion_models)
    info = {
        **model.info,
        "action_models": {
            "dataset": str(push_set.path),
            "train_pushes": len(rows),
            "pushes_available": len(push_set),
            "ranges": {
                m.link.value: asdict(m.action_range) for m in trained if m.kind is MotionKind.ROBOT
            },
        },
    }
    return with_known_supports(replace(model, motion_models=kept + tuple(trained), info=info))


def _candidate(model_path: str, bandwidths: ActionBandwidths):
    """The improved RO+3OE with ``bandwidths`` on the model's action-conditioned models."""

    def build():
        model = worker_cache(("model", model_path), lambda: load_model(model_path))
        candidate = replace(
            model, motion_models=with_action_bandwidths(model.motion_models, bandwidths)
        )
        return build_predictor("ro3oe", PredictorResources(model=candidate, budget=TUNING_BUDGET))

    return worker_cache(("action candidate", model_path, bandwidths), build)


class _ActionValidation:
    """Scores action bandwidths on fixed validation rows."""

    def __init__(self, model_path: str, validation: PushSet, rows, seed: int, options) -> None:
        self.model_path = model_path
        self.validation_path = str(validation.path)
        self.rows = [int(i) for i in rows]
        self.seed = seed
        self.options = options

    def results(self, bandwidths: ActionBandwidths) -> list[ValidationResult]:
        candidate = partial(_candidate, self.model_path, bandwidths)
        jobs = [ValidationJob(candidate, self.validation_path, i, self.seed) for i in self.rows]
        return run_jobs(predict_validation, jobs, self.options, "validation", "push")

    def score(self, bandwidths: ActionBandwidths, with_shapes: bool = False) -> dict:
        del with_shapes  # the validation shapes score the motion profiles, not these
        return _summary(self.results(bandwidths))


def score_action_models(
    model_paths: Sequence[str | Path],
    validation: PushSet,
    max_pushes: int = 120,
    seed: int = 0,
    options: RunOptions | None = None,
) -> list[dict]:
    """Each model's action-conditioned models, at their own action bandwidths, scored as
    :func:`tune_action_bandwidths` scores a trial (improved RO+3OE, tuning budget, mean
    ``d_norm``) on (at most ``max_pushes``) pushes of ``validation``: e.g. the default and
    the tuned bandwidths on a validation set the tuning did not see."""
    options = options or RunOptions()
    rows = select_pushes(validation, max_pushes, seed)
    out = []
    for path in model_paths:
        present = action_models(load_model(path).motion_models)
        if not present:
            msg = f"{path} has no action-conditioned motion models to score"
            raise TrainingError(msg)
        bandwidths = present[0].action_bandwidths
        val = _ActionValidation(str(path), validation, rows, seed, options)
        score = val.score(bandwidths)
        out.append({"model": str(path), "bandwidths": asdict(bandwidths),
                    "validation": str(validation.path), "pushes": len(rows), **score})  # fmt: skip
    return out


def _density_candidate(model_path: str, predictor: str):
    """The improved ``predictor`` on the model as it is, with an uncalibrated density
    (Laplace covariances as they come)."""

    def build():
        model = worker_cache(("model", model_path), lambda: load_model(model_path))
        settings = replace(model.settings, calibration=DensityCalibration(), ro_calibration=None)
        raw = replace(model, settings=settings)
        return build_predictor(predictor, PredictorResources(model=raw, budget=TUNING_BUDGET))

    return worker_cache(("action density candidate", model_path, predictor), build)


def action_density_pushes(
    model: PushModel,
    validation: PushSet,
    max_pushes: int = ACTION_DENSITY_PUSHES,
    seed: int = 0,
    options: RunOptions | None = None,
    predictor: str = "ro3oe",
) -> tuple[list[ValidationResult], list[tuple[float, float, float]]]:
    """The improved ``predictor``'s predictions, with an uncalibrated density and the
    tuning budget (as when the calibration itself is fitted), of (at most ``max_pushes``)
    pushes of ``validation`` at actions no discrete model of ``model`` was trained on, and
    those actions."""
    options = options or RunOptions()
    env_contacts(predictor)  # a predictor with a calibration of its own
    if not action_models(model.motion_models):
        msg = "the model has no action-conditioned motion models to calibrate"
        raise TrainingError(msg)
    rows = select_pushes(validation, max_pushes, seed)
    pushes = validation.training_pushes(rows)
    with tempfile.TemporaryDirectory() as tmp:
        path = str(save_model(model, Path(tmp) / "model.npz"))
        candidate = partial(_density_candidate, path, predictor)
        jobs = [ValidationJob(candidate, str(validation.path), int(i), seed) for i in rows]
        results = run_jobs(predict_validation, jobs, options, "action density", "push")
    kept = [
        (r, p) for r, p in zip(results, pushes, strict=True)
        if r.d_norm is not None and r.laplace is not None
        and not trained_exactly(model.motion_models, p.link, p.action, MotionKind.ROBOT)
    ]  # fmt: skip
    if not kept:
        msg = f"no validation push of {validation.path} was predicted at an untrained action"
        raise TrainingError(msg)
    actions = [(float(p.action[0]), float(p.action[1]), float(p.action[2])) for _, p in kept]
    return [r for r, _ in kept], actions


def density_inputs(results: Sequence[ValidationResult], actions) -> tuple:
    """The arguments after the calibration of
    :func:`~pioneer_push_predictor.training.calibrate.fit_action_scaling` and
    :func:`~pioneer_push_predictor.training.calibrate.score_action_density`."""
    return (
        [r.truth for r in results], [r.means for r in results],
        [r.log_likelihoods for r in results], [r.laplace for r in results],
        [r.deficit for r in results], list(actions), [r.check for r in results],
    )  # fmt: skip


def calibrate_untrained_actions(
    model: PushModel,
    validation: PushSet,
    max_pushes: int = ACTION_DENSITY_PUSHES,
    seed: int = 0,
    options: RunOptions | None = None,
    predictor: str = "ro3oe",
) -> tuple[PushModel, dict]:
    """``model`` with the widening of the improved ``predictor``'s density at untrained
    actions (:class:`~pioneer_push_predictor.learning.DensityCalibration`'s
    ``untrained_action_factor`` and ``untrained_travel_exponent``; ``ro3oe``: of the
    model's ``calibration``, ``ro``: of its ``ro_calibration``, made from ``calibration``
    when it has none) fitted on the :func:`action_density_pushes` of ``validation`` (a
    validation set over the action range), the rest of that calibration kept; and the
    fit's record."""
    from pioneer_push_predictor.training.calibrate import fit_action_scaling

    results, actions = action_density_pushes(
        model, validation, max_pushes, seed, options, predictor
    )
    base = model.settings.calibration_for(env_contacts(predictor))
    chosen, record = fit_action_scaling(base, *density_inputs(results, actions))
    record = {"validation": str(validation.path),
              "validation_pushes": min(max_pushes, len(validation)),
              "predictor": predictor, "budget": asdict(TUNING_BUDGET), **record}  # fmt: skip
    tuned = replace(model, settings=with_calibration(model.settings, predictor, chosen))
    return tuned, record


def tune_action_bandwidths(
    model: PushModel,
    validation: PushSet,
    max_pushes: int = 120,
    seed: int = 0,
    options: RunOptions | None = None,
    grid: dict[str, Sequence[float]] | None = None,
    start: ActionBandwidths | None = None,
) -> tuple[PushModel, dict]:
    """Coordinate descent over ``grid`` (default :data:`ACTION_GRID`) from ``start``
    (default the model's current action bandwidths) on (at most ``max_pushes``) validation
    pushes over the action range: the model with the chosen bandwidths and a record of
    every trial."""
    options = options or RunOptions()
    present = action_models(model.motion_models)
    if not present:
        msg = "the model has no action-conditioned motion models to tune"
        raise TrainingError(msg)
    start = start or present[0].action_bandwidths
    rows = select_pushes(validation, max_pushes, seed)
    with tempfile.TemporaryDirectory() as tmp:
        path = str(save_model(model, Path(tmp) / "model.npz"))
        val = _ActionValidation(path, validation, rows, seed, options)
        chosen, trials = _descend(val, start, grid or ACTION_GRID, options.progress)
    tuned = replace(model, motion_models=with_action_bandwidths(model.motion_models, chosen))
    record = {
        "validation": str(validation.path),
        "validation_pushes": len(rows),
        "predictor": "ro3oe",
        "budget": asdict(TUNING_BUDGET),
        "start": asdict(start),
        "chosen": asdict(chosen),
        "trials": trials,
    }
    return tuned, record
