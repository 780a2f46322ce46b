"""Training runs end to end: datasets (or recorded bags) → a model file and its reports.

These are the runs behind ``pioneer-push train``; each writes the model (``.npz``), a
report beside it (the same path with ``.json``, returned as a dict) and, when it tunes,
the record of every trial (``<stem>.tuning.json``).

- :func:`train_model_file`: a query-density training set → a model, trained on (at most
  ``max_pushes`` of) its pushes, spread evenly over links and contacts. With a
  ``validation`` set the motion bandwidths and the density calibration are then tuned on it
  (:func:`~pioneer_push_predictor.training.tune.tune_model`, with pushes of the validation
  shapes unless ``shape_contacts`` is 0), or taken from a tuned model (``tuning_from``). A
  ``curved_data`` set (a curved object: a cylinder) adds a second model set to the same
  file, trained the same way but with contact frames at the support point
  (:data:`CURVED_CONTACT_CHOICE`), that the improved predictors choose per push where the
  surface looks curved. An ``extra_data`` set (an extra training object: a long box) adds
  its pushes' kernels to the flat set's discrete motion models for the improved predictors
  (:func:`~pioneer_push_predictor.training.model.train_extra_object`; the paper's
  predictors keep the first object's); :func:`add_extra_object_file` adds them to an
  existing model.
- Any twist and duration (:mod:`pioneer_push_predictor.learning.actions`): ``action_data``
  (a training set over an action range) adds action-conditioned motion models beside the
  discrete ones (at most ``action_pushes``, default :data:`DEFAULT_ACTION_PUSHES`);
  ``action_validation`` (a validation set over the range) then tunes their action
  bandwidths (``action_tune_pushes`` pushes, the record under ``actions`` in the tuning
  record) and fits how much wider the density is at untrained actions (its record under
  ``actions.density``). :func:`add_actions_file` adds them to an existing model as it is
  (its contact models, settings and discrete models kept). ``tuning_from`` a model with
  action-conditioned models takes their action bandwidths too, unless
  ``action_validation`` tunes them.
- :func:`make_default_sets`: the datasets of the shipped model
  (``pioneer_push_predictor/data/models/default.npz``): the paper's training set (seed 0)
  and validation set (seed 1), the training cylinder's and the long box's sets (seed 0)
  and, with the action
  range, the action-range training (seed 0) and validation (seed 1) sets, each made only
  when missing. The shipped model trains on 500 pushes of them with seed 0 and is tuned on
  the validation set.
- :func:`find_bag_pushes` and :func:`train_bags_file`: pushes recorded in rosbag2 bags
  (:mod:`pioneer_push_predictor.training.bags`) → a model with the contact models of a base
  model (default the shipped one) and motion models from the bags' pushes; the report
  lists the bags, the pushes used and those skipped with the reason for each.

Pure core, no ROS.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from pioneer_push_predictor.bags.pushes import DEFAULT_TOPICS, PushTopics
from pioneer_push_predictor.config import shipped_model_path
from pioneer_push_predictor.experiments import (
    ACTION_TRAINING_PLAN,
    ACTION_VALIDATION_PLAN,
    CURVED_TRAINING_PLAN,
    EXTRA_ACTION_TRAINING_PLAN,
    EXTRA_TRAINING_PLAN,
    TRAINING_PLAN,
    VALIDATION_PLAN,
    RunOptions,
    ShapePushes,
    load_push_set,
    make_push_set,
    push_set_is_current,
    save_push_set,
    shape_pushes,
)
from pioneer_push_predictor.experiments.trainset import PushSetPlan
from pioneer_push_predictor.learning import (
    ModelSettings,
    PushModel,
    action_models,
    load_model,
    save_model,
    with_action_bandwidths,
)
from pioneer_push_predictor.training.actions import (
    add_action_models,
    calibrate_untrained_actions,
    tune_action_bandwidths,
)
from pioneer_push_predictor.training.bags import (
    MAX_LINK_GAP,
    BagPushes,
    train_from_bags,
    training_pushes_from_bags,
)
from pioneer_push_predictor.training.errors import TrainingError
from pioneer_push_predictor.training.model import (
    DEFAULT_MAX_PUSHES,
    train_extra_object,
    train_from_push_set,
)
from pioneer_push_predictor.training.tune import adopt_tuning, tune_model

#: Action pushes the action-conditioned models train on by default (the action-range
#: training set's 4,000).
DEFAULT_ACTION_PUSHES = 4000


@dataclass(frozen=True)
class TrainingInputs:
    """What a training run reads and how it trains and tunes (module docstring).

    ``data``: the training set; ``validation``: tune on it (``tune_pushes`` pushes;
    ``shape_contacts`` contacts per link on each validation shape for the density
    calibration, 0: the validation set alone); ``tuning_from``: a tuned model whose
    bandwidths and density calibration are taken instead; ``curved_data``: a curved
    object's training set; ``extra_data``: the flat set's extra training object's set (all
    its pushes) and, second, optional, its set over the action range; ``max_pushes``:
    train on at most this many pushes (None: all);
    ``action_data``, ``action_validation``, ``action_pushes``, ``action_tune_pushes``: the
    action-conditioned models and their tuning.
    """

    data: Path | None = None
    validation: Path | None = None
    tuning_from: Path | None = None
    curved_data: Path | None = None
    extra_data: tuple[Path, ...] | None = None
    max_pushes: int | None = None
    seed: int = 0
    tune_pushes: int = 120
    shape_contacts: int = 4
    action_data: Path | None = None
    action_validation: Path | None = None
    action_pushes: int | None = None
    action_tune_pushes: int = 120


#: How the curved set's training pushes choose their contact frames: at the support
#: point, as the improved predictors choose it on the curved set (the likeliest feature
#: under the contact model lies beside the touched point on a round surface).
CURVED_CONTACT_CHOICE = "support"


@dataclass(frozen=True)
class DefaultSets:
    """The datasets behind the shipped model (:func:`make_default_sets`)."""

    training: Path
    validation: Path
    curved: Path
    extra: Path | None = None
    extra_action: Path | None = None
    action_training: Path | None = None
    action_validation: Path | None = None

    def training_inputs(self, given: TrainingInputs) -> TrainingInputs:
        """``given`` training on these sets (the action-range ones when made), with at most
        :data:`~pioneer_push_predictor.training.model.DEFAULT_MAX_PUSHES` pushes unless
        ``given`` says otherwise."""
        out = replace(
            given,
            data=self.training,
            validation=self.validation,
            curved_data=self.curved,
            extra_data=tuple(p for p in (self.extra, self.extra_action) if p is not None),
            max_pushes=given.max_pushes or DEFAULT_MAX_PUSHES,
        )
        if self.action_training is not None:
            out = replace(
                out, action_data=self.action_training, action_validation=self.action_validation
            )
        return out


def make_default_sets(
    data_dir: Path,
    action_range: bool = False,
    options: RunOptions | None = None,
    say: Callable[[str], None] | None = None,
) -> DefaultSets:
    """The shipped model's datasets under ``data_dir`` (module docstring), each made only
    when its file is missing or was made by another plan or seed
    (:func:`~pioneer_push_predictor.experiments.push_set_is_current`; ``say`` is told
    ``making <path> (seed <seed>)`` first)."""
    data_dir.mkdir(parents=True, exist_ok=True)
    sets = DefaultSets(
        data_dir / "training_set.npz",
        data_dir / "validation_set.npz",
        data_dir / "training_cylinder_set.npz",
        data_dir / "training_long_box_set.npz",
    )
    assert sets.extra is not None
    plans: list[tuple[Path, PushSetPlan, int]] = [
        (sets.training, TRAINING_PLAN, 0),
        (sets.validation, VALIDATION_PLAN, 1),
        (sets.curved, CURVED_TRAINING_PLAN, 0),
        (sets.extra, EXTRA_TRAINING_PLAN, 0),
    ]
    if action_range:
        action_training = data_dir / "action_training_set.npz"
        action_validation = data_dir / "action_validation_set.npz"
        extra_action = data_dir / "training_long_box_action_set.npz"
        sets = replace(sets, action_training=action_training, action_validation=action_validation,
                       extra_action=extra_action)  # fmt: skip
        plans += [(action_training, ACTION_TRAINING_PLAN, 0),
                  (action_validation, ACTION_VALIDATION_PLAN, 1),
                  (extra_action, EXTRA_ACTION_TRAINING_PLAN, 0)]  # fmt: skip
    for path, plan, seed in plans:
        if not push_set_is_current(path, plan, seed):
            if say is not None:
                again = " again: made by another plan" if path.exists() else ""
                say(f"making {path}{again} (seed {seed})")
            save_push_set(make_push_set(plan, seed, options), path, plan, seed)
    return sets


def train_model_file(
    inputs: TrainingInputs, out: Path, command: str, options: RunOptions | None = None
) -> dict[str, Any]:
    """Train on ``inputs.data`` (then the curved set, the extra object, the
    action-conditioned models and the tuning, as given), write the model to ``out`` with
    its report and tuning record; the report. ``command``: recorded as the model's provenance.

    Raises:
        TrainingError, ModelFileError, ValueError: an input cannot be read or trained on.
    """
    options = options or RunOptions()
    if inputs.data is None:
        raise TrainingError("no training set to train on")
    push_set = load_push_set(inputs.data)
    model = train_from_push_set(
        push_set, inputs.max_pushes, inputs.seed, info={"command": command}
    )
    if inputs.curved_data is not None:
        curved = _train_curved(inputs.curved_data, inputs.max_pushes, inputs.seed, model.settings)
        model = replace(model, curved=curved)
    if inputs.action_data is not None:
        model = _add_actions(model, inputs.action_data, inputs)
    if inputs.extra_data:
        model = _train_extra(model, inputs.extra_data, inputs.seed)
    tuning: dict[str, Any] | None = None
    if inputs.tuning_from is not None:
        source = load_model(inputs.tuning_from)
        model = adopt_tuning(model, source)
        tuned_actions = action_models(source.motion_models)
        if tuned_actions and inputs.action_validation is None:
            bandwidths = tuned_actions[0].action_bandwidths
            motions = with_action_bandwidths(model.motion_models, bandwidths)
            model = replace(model, motion_models=motions)
    elif inputs.validation is not None:
        model, tuning = _tune(model, inputs.validation, inputs, out, options)
    if inputs.action_validation is not None:
        model, action_tuning = _tune_actions(model, inputs.action_validation, inputs, out, options)
        tuning = {**(tuning or {}), "actions": action_tuning}
    out.parent.mkdir(parents=True, exist_ok=True)
    save_model(model, out)
    report: dict[str, Any] = {
        "model": str(out),
        "dataset": str(inputs.data),
        "train_pushes": model.info["train_pushes"],
        "seed": model.seed,
        "command": command,
        "settings": asdict(model.settings),
    }
    if tuning is not None:
        tuning_path = _tuning_path(out)
        _write_json(tuning_path, tuning)
        report["tuning"] = {"record": str(tuning_path)}
        for key in ("paper", "context", "actions"):
            if key in tuning:
                report["tuning"][key] = tuning[key]["chosen"]
        for key in ("calibration", "ro_calibration"):
            if key in tuning:
                report["tuning"][key] = tuning[key]
    for key in ("action_models", "extra_object"):
        if key in model.info:
            report[key] = model.info[key]
    _write_json(out.with_suffix(".json"), report)
    return report


def add_actions_file(
    inputs: TrainingInputs,
    out: Path,
    command: str,
    base_model: Path | None = None,
    options: RunOptions | None = None,
) -> dict[str, Any]:
    """``base_model`` (default the shipped one) with action-conditioned motion models from
    ``inputs.action_data`` (tuned on ``inputs.action_validation`` when given), written to
    ``out`` with its report (returned) and tuning record.

    The base model's report and tuning record (beside it, when there) are carried over, with
    the action models' entries added: ``out`` may be the base model itself (the shipped model
    gets its action models this way, its own provenance kept). The command that added them is
    ``action_models.command``.

    Raises:
        TrainingError, ModelFileError, ValueError: an input cannot be read or trained on.
    """
    options = options or RunOptions()
    base_path = base_model or shipped_model_path()
    if inputs.action_data is None:
        raise TrainingError("no action-range training set to add action-conditioned models from")
    base = load_model(base_path)
    base_report = _read_json(base_path.with_suffix(".json"))
    base_tuning = _read_json(_tuning_path(base_path))
    model = _add_actions(base, inputs.action_data, inputs)
    info = {**model.info, "command": base.info.get("command", command),
            "base_model": str(base_path)}  # fmt: skip
    info["action_models"] = {**info["action_models"], "command": command}
    model = replace(model, info=info)
    tuning = None
    if inputs.action_validation is not None:
        model, tuning = _tune_actions(model, inputs.action_validation, inputs, out, options)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_model(model, out)
    report: dict[str, Any] = {
        **base_report,
        "model": str(out),
        "base_model": str(base_path),
        "seed": model.seed,
        "command": base_report.get("command", command),
        "action_models": model.info["action_models"],
    }
    if tuning is not None:
        tuning_path = _tuning_path(out)
        _write_json(tuning_path, {**base_tuning, "actions": tuning})
        report["tuning"] = {**base_report.get("tuning", {}), "record": str(tuning_path),
                            "actions": tuning["chosen"]}  # fmt: skip
    else:
        _carry_tuning(base_tuning, base_path, out)
    _write_json(out.with_suffix(".json"), report)
    return report


def _train_curved(
    data: Path, max_pushes: int | None, seed: int, settings: ModelSettings
) -> PushModel:
    """The curved set: trained on ``data`` with ``settings`` (those the flat set was trained
    with), its contact frames at :data:`CURVED_CONTACT_CHOICE`."""
    motion = replace(settings.motion, contact_choice=CURVED_CONTACT_CHOICE)
    return train_from_push_set(
        load_push_set(data), max_pushes, seed, replace(settings, motion=motion)
    )


def replace_curved_file(
    inputs: TrainingInputs, out: Path, command: str, base_model: Path | None = None
) -> dict[str, Any]:
    """``base_model`` (default the shipped one) with its curved set trained again on
    ``inputs.curved_data`` (as :func:`train_model_file` trains it: the untuned settings the
    old curved set was trained with, at most ``inputs.max_pushes`` pushes, else as many as
    the old one, seed ``inputs.seed``), everything else kept; written to ``out`` with the
    base model's report and tuning record. The density calibration was fitted with the old
    curved set: refit it (``scripts/recalibrate.py``).

    Raises:
        TrainingError, ModelFileError, ValueError: an input cannot be read or trained on.
    """
    base_path = base_model or shipped_model_path()
    if inputs.curved_data is None:
        raise TrainingError("no curved training set to train the curved set on")
    base = load_model(base_path)
    old = base.curved
    settings = ModelSettings() if old is None else old.settings
    pushes = inputs.max_pushes or (None if old is None else old.info.get("train_pushes"))
    curved = _train_curved(inputs.curved_data, pushes or DEFAULT_MAX_PUSHES, inputs.seed,
                           settings)  # fmt: skip
    curved = replace(curved, info={**curved.info, "command": command})
    model = replace(base, curved=curved)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_model(model, out)
    made = {k: curved.info[k] for k in ("dataset", "train_pushes", "command")}
    report = {**_read_json(base_path.with_suffix(".json")), "model": str(out), "curved": made}
    _carry_tuning(_read_json(_tuning_path(base_path)), base_path, out)
    _write_json(out.with_suffix(".json"), report)
    return report


def add_extra_object_file(
    inputs: TrainingInputs, out: Path, command: str, base_model: Path | None = None
) -> dict[str, Any]:
    """``base_model`` (default the shipped one) with the kernels of the extra training
    object ``inputs.extra_data`` in its flat set's discrete motion models (an earlier extra
    object's replaced; :func:`~pioneer_push_predictor.training.model.train_extra_object`,
    every push of the set, seed ``inputs.seed``), everything else kept; written to ``out``
    with the base model's report and tuning record. The density calibration was fitted
    without them: refit it (``scripts/recalibrate.py``).

    Raises:
        TrainingError, ModelFileError, ValueError: an input cannot be read or trained on.
    """
    base_path = base_model or shipped_model_path()
    if not inputs.extra_data:
        raise TrainingError("no extra object's training set to add")
    model = _train_extra(load_model(base_path), inputs.extra_data, inputs.seed, command)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_model(model, out)
    report = {**_read_json(base_path.with_suffix(".json")), "model": str(out),
              "extra_object": model.info["extra_object"]}  # fmt: skip
    _carry_tuning(_read_json(_tuning_path(base_path)), base_path, out)
    _write_json(out.with_suffix(".json"), report)
    return report


def _train_extra(
    model: PushModel, sets: Sequence[Path], seed: int, command: str | None = None
) -> PushModel:
    """:func:`~pioneer_push_predictor.training.model.train_extra_object` on the extra
    object's training set and, when given second, its set over the action range."""
    if len(sets) > 2:
        msg = f"give the extra object's set and at most its action-range set, got {len(sets)}"
        raise TrainingError(msg)
    action = load_push_set(sets[1]) if len(sets) > 1 else None
    info = None if command is None else {"command": command}
    return train_extra_object(model, load_push_set(sets[0]), None, seed, info, action)


def _tuning_path(model_path: Path) -> Path:
    """The tuning record beside a model file (``<stem>.tuning.json``)."""
    return model_path.with_name(model_path.stem + ".tuning.json")


def _carry_tuning(record: dict[str, Any], base_path: Path, out: Path) -> None:
    """Write the base model's tuning ``record`` (if any) beside ``out``, unless it is
    already there (``out`` the base model itself)."""
    if record and _tuning_path(out) != _tuning_path(base_path):
        _write_json(_tuning_path(out), record)


def _read_json(path: Path) -> dict[str, Any]:
    """The JSON object at ``path``; an empty dict when there is none."""
    if not path.exists():
        return {}
    data = json.loads(path.read_text(encoding="utf-8"))
    return data if isinstance(data, dict) else {}


def _tune(
    model: PushModel, validation_path: Path, inputs: TrainingInputs, out: Path,
    options: RunOptions,
) -> tuple[PushModel, dict[str, Any]]:  # fmt: skip
    validation = load_push_set(validation_path)
    shapes: list[ShapePushes] | None = None if inputs.shape_contacts else []
    if inputs.shape_contacts:
        shapes = shape_pushes(model, contacts_per_link=inputs.shape_contacts, seed=inputs.seed,
                              options=options)  # fmt: skip
    tuned, record = tune_model(
        model, validation, inputs.tune_pushes, seed=inputs.seed, options=options, shapes=shapes
    )
    info = {
        **tuned.info,
        "tuning": {
            "paper": record["paper"]["chosen"],
            "context": record["context"]["chosen"],
            "calibration": record["calibration"]["chosen"],
            "validation": record["validation"],
            "record": out.name.replace(".npz", ".tuning.json"),
        },
    }
    return replace(tuned, info=info), record


def _add_actions(model: PushModel, action_data: Path, inputs: TrainingInputs) -> PushModel:
    """``model`` with action-conditioned motion models from ``action_data`` (and its curved
    set unchanged)."""
    pushes = inputs.action_pushes or DEFAULT_ACTION_PUSHES
    return add_action_models(model, load_push_set(action_data), pushes, inputs.seed)


def _tune_actions(
    model: PushModel, validation: Path, inputs: TrainingInputs, out: Path, options: RunOptions
) -> tuple[PushModel, dict[str, Any]]:
    """Tune the action bandwidths on ``validation``, then fit the density's widening at
    untrained actions on it; the record of both (the widening's under ``density``)."""
    push_set = load_push_set(validation)
    tuned, record = tune_action_bandwidths(
        model, push_set, inputs.action_tune_pushes, seed=inputs.seed, options=options
    )
    tuned, density = calibrate_untrained_actions(tuned, push_set, seed=inputs.seed,
                                                 options=options)  # fmt: skip
    record = {**record, "density": density}
    info = {**tuned.info}
    info["action_models"] = {**info.get("action_models", {}), "tuning": record["chosen"],
                             "density": density["chosen"],
                             "record": out.name.replace(".npz", ".tuning.json")}  # fmt: skip
    return replace(tuned, info=info), record


@dataclass(frozen=True)
class BagTrainingInputs:
    """A training run on recorded pushes: the ``bags`` (each a bag or a folder of bags), the
    ``base_model`` whose contact models are kept (None: the shipped one), the pushing
    ``link`` (None: the one nearest the object at the start), pushes skipped whose link
    starts farther than ``max_link_gap`` (m) from the object, the robot's ``topics``."""

    bags: tuple[Path, ...]
    base_model: Path | None = None
    link: str | None = None
    max_link_gap: float = MAX_LINK_GAP
    topics: PushTopics = DEFAULT_TOPICS
    seed: int = 0

    @property
    def base_path(self) -> Path:
        """The base model's file."""
        return self.base_model or shipped_model_path()


def find_bag_pushes(
    inputs: BagTrainingInputs,
    progress: Callable[[int], None] | None = None,
    warn: Callable[[str], None] | None = None,
) -> tuple[PushModel, BagPushes]:
    """The base model and the training pushes in the bags (used and skipped);
    ``progress``/``warn`` as in
    :func:`~pioneer_push_predictor.training.bags.training_pushes_from_bags`.

    Raises:
        TrainingError, ModelFileError: the base model or a bag cannot be read.
    """
    base = load_model(inputs.base_path)
    found = training_pushes_from_bags(
        inputs.bags,
        link=inputs.link,
        links=tuple(base.contact_models),
        topics=inputs.topics,
        max_link_gap=inputs.max_link_gap,
        seed=inputs.seed,
        progress=progress,
        warn=warn,
    )
    return base, found


def train_bags_file(
    inputs: BagTrainingInputs, base: PushModel, found: BagPushes, out: Path, command: str
) -> dict[str, Any]:
    """Motion models from the ``found`` pushes (:func:`find_bag_pushes`), contact models
    from ``base``, written to ``out`` with its report (returned).

    Raises:
        TrainingError: none of the pushes is usable, or learning refuses them.
    """
    summary = found.summary()
    if not found.pushes:
        n, bags = summary["pushes_found"], len(summary["bags"])
        why = (
            f"none of the {n} pushes found in {bags} bag(s) is usable (reasons above)"
            if n
            else f"no pushes in {bags} bag(s): no run of non-zero commands on "
            f"{inputs.topics.cmd_vel}"
        )
        raise TrainingError(why)
    info = {
        "command": command,
        "base_model": str(inputs.base_path),
        "bags": [str(b) for b in summary["bags"]],
        "train_pushes": summary["pushes_used"],
        "pushes_skipped": summary["pushes_skipped"],
    }
    model = train_from_bags(base, found.pushes, inputs.seed, info)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_model(model, out)
    report = {
        "model": str(out),
        "base_model": str(inputs.base_path),
        "train_pushes": summary["pushes_used"],
        "seed": model.seed,
        "command": command,
        "settings": asdict(model.settings),
        "link": inputs.link or "auto",
        "max_link_gap_m": inputs.max_link_gap,
        **summary,
    }
    _write_json(out.with_suffix(".json"), report)
    return report


def _write_json(path: Path, value: dict[str, Any]) -> None:
    path.write_text(json.dumps(value, indent=2) + "\n", encoding="utf-8")


__all__ = [
    "DEFAULT_ACTION_PUSHES",
    "BagTrainingInputs",
    "DefaultSets",
    "TrainingInputs",
    "add_actions_file",
    "add_extra_object_file",
    "find_bag_pushes",
    "make_default_sets",
    "train_bags_file",
    "train_model_file",
]
