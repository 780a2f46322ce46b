"""Datasets → a :class:`~pioneer_push_predictor.learning.PushModel`; the shipped model.

The contact models are learned from the training set's first shot with each link in full
contact (the link poses stored in the dataset), the motion models from its pushes —
all of them, or ``max_pushes`` spread evenly over links and contacts
(:func:`~pioneer_push_predictor.experiments.trainset.select_pushes`; the paper's 100/200/500).
"""

from __future__ import annotations

from pioneer_push_predictor.experiments.trainset import PushSet, select_pushes
from pioneer_push_predictor.learning import ModelSettings, PushModel, train_model
from pioneer_push_predictor.learning.errors import LearningError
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
