"""An extra training object: its pushes join the flat set's kernels for the improved
predictors, while the paper's predictors keep the one training object's."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from pioneer_push_predictor.cli import main
from pioneer_push_predictor.experiments import load_push_set
from pioneer_push_predictor.learning import (
    STRAIGHT,
    LearningError,
    PushPredictor,
    action_models,
    context_model,
    discrete_model,
    load_model,
)
from pioneer_push_predictor.learning.motion import with_extra_kernels


def _added(tiny_model, extra_sets, out) -> int:
    """``train --extra-data`` on ``tiny_model``; ``extra_sets``: paths, space-separated."""
    return main(["train", "--base-model", str(tiny_model), "--extra-data",
                 *str(extra_sets).split(), "--out", str(out)])  # fmt: skip


def test_extra_kernels_follow_the_primary_ones_and_the_paper_keeps_its_own(
    tiny_model, tiny_set, tmp_path
):
    out = tmp_path / "extra.npz"
    assert _added(tiny_model, tiny_set, out) == 0
    base, model = load_model(tiny_model), load_model(out)
    report = json.loads(out.with_suffix(".json").read_text())
    assert report["extra_object"]["train_pushes"] == len(load_push_set(tiny_set))
    assert model.info["extra_object"]["object"] == "training_cube"
    for old, new in zip(base.motion_models, model.motion_models, strict=True):
        assert new.primary_kernels == len(old) and len(new) > len(old)
        np.testing.assert_array_equal(new.m[: len(old)], old.m)
        assert new.weights.sum() == pytest.approx(1.0)
    # The paper's predictors see exactly the base model's kernels: the same predictions.
    for old, new in zip(discrete_model(base).motion_models, discrete_model(model).motion_models,
                        strict=True):  # fmt: skip
        np.testing.assert_array_equal(new.u, old.u)
        assert new.primary_kernels is None and len(new) == len(old)
    features = load_push_set(tiny_set).features[0]
    a, b = (PushPredictor(discrete_model(m)).predict(features, STRAIGHT, link="front",
                                                     num_env_contacts=3, rng=2)
            for m in (base, model))  # fmt: skip
    np.testing.assert_array_equal(a.object_poses, b.object_poses)
    # The improved predictors search with every kernel.
    searched = context_model(model).motion_models
    assert all(len(c) > len(o) for c, o in zip(searched, base.motion_models, strict=True))


def test_adding_again_replaces_the_extra_kernels(tiny_model, tiny_set, tmp_path):
    out = tmp_path / "extra.npz"
    assert _added(tiny_model, tiny_set, out) == 0
    first = [len(m) for m in load_model(out).motion_models]
    assert _added(out, tiny_set, out) == 0  # in place, on the model that has them
    assert [len(m) for m in load_model(out).motion_models] == first


def test_bad_extra_inputs_are_refused(tiny_model, tmp_path, capsys):
    assert _added(tiny_model, tmp_path / "none.npz", tmp_path / "m.npz") == 1
    assert "does not exist" in capsys.readouterr().err
    model = load_model(tiny_model)
    front, side = (next(m for m in model.motion_models if m.link.value == lk and
                        m.kind == "robot") for lk in ("front", "side"))  # fmt: skip
    with pytest.raises(LearningError, match="do not belong"):
        with_extra_kernels(front, side)
    with pytest.raises(LearningError, match="contexts exactly when"):
        with_extra_kernels(front, replace(front, context=None))
    with pytest.raises(LearningError, match="primary_kernels must be in"):
        replace(front, primary_kernels=len(front) + 1)


def test_an_action_range_set_joins_the_action_conditioned_models(
    tiny_model, tiny_set, tiny_action_set, tmp_path
):
    with_actions = tmp_path / "actions.npz"
    assert main(["train", "--base-model", str(tiny_model), "--action-data",
                 str(tiny_action_set), "--out", str(with_actions)]) == 0  # fmt: skip
    out = tmp_path / "extra.npz"
    assert main(["train", "--base-model", str(with_actions), "--extra-data", str(tiny_set),
                 str(tiny_action_set), "--out", str(out)]) == 0  # fmt: skip
    base, model = (action_models(load_model(p).motion_models) for p in (with_actions, out))
    for old, new in zip(base, model, strict=True):
        assert new.primary_kernels == len(old) == len(new) // 2  # the same set twice
        np.testing.assert_array_equal(new.actions[: len(old)], old.actions)
        assert new.action_range == old.action_range
        assert new.action_bandwidths == old.action_bandwidths
        assert new.known_support  # the familiarity references of the merged kernels
    info = load_model(out).info["extra_object"]
    assert info["action_train_pushes"] == len(load_push_set(tiny_action_set))
    # Adding the training set alone drops the action-range kernels of the earlier one.
    again = tmp_path / "again.npz"
    assert _added(out, tiny_set, again) == 0
    for old, new in zip(base, action_models(load_model(again).motion_models), strict=True):
        assert new.primary_kernels is None and len(new) == len(old) and new.known_support
    # Without action-conditioned models there is nothing to add an action set to.
    assert _added(tiny_model, f"{tiny_set} {tiny_action_set}", tmp_path / "x.npz") == 1
