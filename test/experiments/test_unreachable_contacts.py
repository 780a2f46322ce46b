"""Test-push contacts (feasible_contacts) on objects no link can reach: the refusal says why."""

from __future__ import annotations

import numpy as np
import pytest

from pioneer_push_predictor import robot
from pioneer_push_predictor.config import shipped_model_path
from pioneer_push_predictor.experiments import (
    ExperimentError,
    feasible_contacts,
    object_pose_on_ground,
    take_shot,
)
from pioneer_push_predictor.learning import load_model
from pioneer_push_predictor.sim import World
from pioneer_push_predictor.sim.objects import parse_object


def test_bumper_reach_note():
    assert robot.bumper_reach_note(robot.LINK_Z_RANGE[0]) == ""
    assert robot.bumper_reach_note(0.12) == ""
    note = robot.bumper_reach_note(0.03)
    assert "0.030 m" in note and "0.04 m" in note


def test_contacts_on_an_object_below_the_bumper_say_so():
    model = load_model(shipped_model_path())
    spec = parse_object("type: box\nsize: [0.2, 0.2, 0.03]\nmass: 0.5\n", name="low_slab")
    world = World(spec, (0.15, 0.35))
    shot = take_shot(world, object_pose_on_ground(world, 1.1, 0.2, 0.2), 0.15, rng=0)
    link = robot.Link.FRONT
    with pytest.raises(ExperimentError, match=r"below the bumper's lower edge \(0\.04 m\)"):
        feasible_contacts(
            world, shot, model.contact_models[link], 1, model.settings.query,
            rng=np.random.default_rng(0),
        )  # fmt: skip
