"""A tiny query-density training set and model (as in test/training), once per session."""

from __future__ import annotations

from dataclasses import replace

import pytest

from pioneer_push_predictor.learning import ModelSettings, MotionSettings, save_model
from pioneer_push_predictor.training import (
    TRAINING_PLAN,
    load_push_set,
    make_push_set,
    save_push_set,
    train_from_push_set,
)

#: 4 contacts per link, 1 repeat: 12 front + 8 side pushes.
TINY_PLAN = replace(TRAINING_PLAN, contacts_per_link=4, repeats=1)


@pytest.fixture(scope="session")
def tiny_set(tmp_path_factory):
    path = tmp_path_factory.mktemp("data") / "tiny.npz"
    save_push_set(make_push_set(TINY_PLAN, seed=3), path, TINY_PLAN, 3)
    return path


@pytest.fixture(scope="session")
def tiny_model(tiny_set, tmp_path_factory):
    settings = ModelSettings(motion=MotionSettings(oe_frames_per_push=3))
    model = train_from_push_set(load_push_set(tiny_set), None, 0, settings)
    path = tmp_path_factory.mktemp("model") / "tiny_model.npz"
    save_model(model, path)
    return path
