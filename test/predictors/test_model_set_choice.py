"""The improved predictors' model set: the curved set on a round shot, the flat set on a
prism's, whatever the touched patch looks like."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pioneer_push_predictor.config import shipped_model_path
from pioneer_push_predictor.experiments import (
    full_contact_link_pose,
    object_pose_on_ground,
    take_shot,
)
from pioneer_push_predictor.learning import STRAIGHT, load_model
from pioneer_push_predictor.predictors import (
    PredictorError,
    PredictorResources,
    PushQuery,
    build_predictor,
)
from pioneer_push_predictor.predictors.learned import FlatCurved, shot_is_round
from pioneer_push_predictor.robot import Link
from pioneer_push_predictor.sim import World, load_object

#: Validation shapes (none of them a test object).
VALIDATION = Path(__file__).resolve().parents[2] / "examples" / "validation_objects"


@pytest.fixture(scope="module")
def ro():
    return build_predictor("ro", PredictorResources(model=load_model(shipped_model_path())))


def _shot_and_link(name: str):
    world = World(load_object(name))
    shot = take_shot(world, object_pose_on_ground(world, 1.1, 0.1, 0.3), 0.1, 4)
    return shot, full_contact_link_pose(world, shot, Link.FRONT)


@pytest.mark.parametrize(
    ("name", "round_", "model_set"),
    [
        ("training_cylinder", True, "curved"),
        (str(VALIDATION / "val_small_hexagonal_prism.yaml"), False, "flat"),
        ("training_cube", False, "flat"),
    ],
)
def test_the_shots_shape_chooses_the_model_set(ro, name, round_, model_set):
    shot, link_pose = _shot_and_link(name)
    assert shot_is_round(shot.features) is round_
    query = PushQuery(shot.features, Link.FRONT, link_pose, STRAIGHT)
    assert isinstance(ro, FlatCurved) and ro.selection == "shape"
    assert ro.choose(query, np.random.default_rng(0))[1] == model_set
    assert ro.predict(query, np.random.default_rng(0)).notes["model_set"] == model_set


def test_a_shot_that_does_not_reconstruct_falls_back_to_the_patch(ro):
    shot, link_pose = _shot_and_link("training_cylinder")
    d = np.linalg.norm(shot.features.positions - link_pose[:3], axis=1)
    few = shot.features.subset(np.argsort(d)[:8])
    assert shot_is_round(few) is None
    query = PushQuery(few, Link.FRONT, link_pose, STRAIGHT)
    index, _ = ro.choose(query, np.random.default_rng(0))
    patch = ro.selector.choose(few, Link.FRONT, link_pose, np.random.default_rng(0)).index
    assert index == patch


def test_an_unknown_selection_is_refused(ro):
    searches = (ro.experts[0].predictor, ro.experts[1].predictor)
    with pytest.raises(PredictorError, match="selection must be one of"):
        FlatCurved(searches, 0, selection="by_colour")
