"""Datasets → a :class:`~pioneer_push_predictor.learning.PushModel`; the shipped model.

The contact models are learned from the training set's first shot with each link in full
contact (the link poses stored in the dataset), the motion models from its pushes —
all of them, or ``max_pushes`` spread evenly over links and contacts
(:func:`~pioneer_push_predictor.experiments.trainset.select_pushes`; the paper's 100/200/500).
:func:`train_extra_object` adds a second training object's pushes to the motion models'
kernels for the improved predictors (the paper's predictors keep the first object's).
"""

from __future__ import annotations

import numpy as np

from pioneer_push_predictor.experiments.trainset import PushSet, select_pushes
from pioneer_push_predictor.learning import (
    ModelSettings,
    PushModel,
    action_models,
    train_action_motion_models,
    train_model,
    with_extra_object,
    with_known_supports,
)
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.learning.motion import train_motion_models
from pioneer_push_predictor.training.errors import TrainingError

#: Training pushes of the shipped model (the paper's best set-up: 500).
DEFAULT_MAX_PUSHES = 500
DEFAULT_SEED = 0


def train_from_push_set(
    push_set: PushSet,
    max_pushes: int | None = None,
    seed: int = 0,
    settings: ModelSettings | None = None,
    info: dict | None = None,
) -> PushModel:
    """Train on (at most ``max_pushes`` of) a query-density training set."""
    rows = select_pushes(push_set, max_pushes, seed)
    pushes = push_set.training_pushes(rows)
    provenance = {
        "dataset": str(push_set.path),
        "train_pushes": len(rows),
        "pushes_available": len(push_set),
        "object": push_set.dataset.object_name,
    }
    provenance.update(info or {})
    try:
        return train_model(
            push_set.features[0], push_set.contact_link_poses, pushes, settings, seed, provenance
        )
    except LearningError as err:
        msg = f"training on {push_set.path} failed: {err}"
        raise TrainingError(msg) from err


def train_extra_object(
    model: PushModel,
    push_set: PushSet,
    max_pushes: int | None = None,
    seed: int = 0,
    info: dict | None = None,
    action_set: PushSet | None = None,
) -> PushModel:
    """``model`` with the kernels of an extra training object added to its motion models
    (:func:`~pioneer_push_predictor.learning.with_extra_object`): discrete motion models
    trained on (at most ``max_pushes`` of) ``push_set`` and, with an ``action_set`` (the
    object's pushes over the action range), action-conditioned ones on all of it, with
    ``model``'s contact models, settings, action ranges and action bandwidths. An earlier
    extra object's kernels are replaced.

    One object shows the models only the motions its own proportions allow: the training
    cube's centre lies 10–14 cm behind any face it is pushed on, so a box pushed on the end
    of its long side (the centre 18 cm or more behind the face) was predicted to turn with
    the robot like the cube, while it slides along the bumper and turns the other way.
    """
    rows = select_pushes(push_set, max_pushes, seed)
    s = model.settings
    try:
        extra = train_motion_models(
            push_set.training_pushes(rows), model.contact_models, model.environment_model,
            s.motion, s.contact, s.query, np.random.default_rng([seed, 17]),
        )  # fmt: skip
        if action_set is not None:
            extra += _extra_action_models(model, action_set, seed)
    except LearningError as err:
        msg = f"training on the extra object's sets failed: {err}"
        raise TrainingError(msg) from err
    provenance = {
        "dataset": str(push_set.path),
        "object": push_set.dataset.object_name,
        "train_pushes": len(rows),
        "pushes_available": len(push_set),
        **(info or {}),
    }
    if action_set is not None:
        provenance["action_dataset"] = str(action_set.path)
        provenance["action_train_pushes"] = len(action_set)
    # Action-conditioned models whose kernels changed lost their familiarity references.
    return with_known_supports(with_extra_object(model, extra, provenance))


def _extra_action_models(model: PushModel, action_set: PushSet, seed: int) -> list:
    """Action-conditioned motion models of the extra object's ``action_set`` over the
    ranges and with the action bandwidths of ``model``'s own."""
    own = action_models(model.motion_models)
    if not own:
        msg = (
            f"the model has no action-conditioned motion models to add {action_set.path}'s "
            "pushes to (add them first: train --action-data)"
        )
        raise TrainingError(msg)
    ranges = {m.link: m.action_range for m in own}
    s = model.settings
    trained = train_action_motion_models(
        action_set.training_pushes(), model.contact_models, model.environment_model,
        s.motion, s.contact, s.query, np.random.default_rng([seed, 19]), ranges,
        own[0].action_bandwidths,
    )  # fmt: skip
    return list(trained)
