"""Training runs as library calls (what ``pioneer-push train`` runs): the shipped model's
datasets, a training run's model file and report."""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict

import pytest

from pioneer_push_predictor.experiments import (
    ACTION_TRAINING_PLAN,
    ACTION_VALIDATION_PLAN,
    CURVED_TRAINING_PLAN,
    EXTRA_ACTION_TRAINING_PLAN,
    EXTRA_TRAINING_PLAN,
    TRAINING_PLAN,
    VALIDATION_PLAN,
)
from pioneer_push_predictor.learning import load_model
from pioneer_push_predictor.training import DEFAULT_MAX_PUSHES, TrainingError
from pioneer_push_predictor.training.pipeline import (
    TrainingInputs,
    make_default_sets,
    train_model_file,
)


def test_default_sets_are_reused_when_present(tiny_set, tmp_path):
    plans = {
        "training_set": (TRAINING_PLAN, 0),
        "validation_set": (VALIDATION_PLAN, 1),
        "training_cylinder_set": (CURVED_TRAINING_PLAN, 0),
        "training_long_box_set": (EXTRA_TRAINING_PLAN, 0),
        "training_long_box_action_set": (EXTRA_ACTION_TRAINING_PLAN, 0),
        "action_training_set": (ACTION_TRAINING_PLAN, 0),
        "action_validation_set": (ACTION_VALIDATION_PLAN, 1),
    }
    for name, (plan, seed) in plans.items():
        shutil.copy(tiny_set, tmp_path / f"{name}.npz")
        # The summary of a set made by its plan (the plan is what makes a set current).
        summary = {"seed": seed, "plan": asdict(plan)}
        (tmp_path / f"{name}.json").write_text(json.dumps(summary), encoding="utf-8")
    said: list[str] = []
    sets = make_default_sets(tmp_path, action_range=True, say=said.append)
    assert said == []  # nothing made: every file was there
    assert sets.curved == tmp_path / "training_cylinder_set.npz"
    assert sets.extra == tmp_path / "training_long_box_set.npz"
    given = TrainingInputs(seed=3, action_data=tmp_path / "mine.npz")
    inputs = sets.training_inputs(given)
    assert inputs.data == tmp_path / "training_set.npz" and inputs.seed == 3
    assert inputs.extra_data == (sets.extra, sets.extra_action)
    assert inputs.max_pushes == DEFAULT_MAX_PUSHES
    assert inputs.action_data == tmp_path / "action_training_set.npz"
    flat = make_default_sets(tmp_path, say=said.append)
    assert flat.action_training is None and said == []
    kept = flat.training_inputs(TrainingInputs(max_pushes=7, action_data=tmp_path / "mine.npz"))
    assert kept.max_pushes == 7 and kept.action_data == tmp_path / "mine.npz"


def test_a_training_run_writes_the_model_and_returns_its_report(tiny_set, tmp_path):
    out = tmp_path / "sub" / "m.npz"
    report = train_model_file(TrainingInputs(data=tiny_set, max_pushes=6, seed=1), out, "cmd")
    assert json.loads(out.with_suffix(".json").read_text()) == report
    assert report["train_pushes"] == 6 and report["seed"] == 1 and "tuning" not in report
    model = load_model(out)
    assert model.info["command"] == "cmd" and model.info["train_pushes"] == 6
    assert not out.with_name("m.tuning.json").exists()
    with pytest.raises(TrainingError, match="no training set"):
        train_model_file(TrainingInputs(), tmp_path / "x.npz", "cmd")
