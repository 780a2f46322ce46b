"""The improved predictors' check: one nominal simulation of the shot's reconstructed
shape, whose disagreement with the learned prediction widens the density."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pioneer_push_predictor.config import shipped_model_path
from pioneer_push_predictor.experiments import (
    full_contact_link_pose,
    object_pose_on_ground,
    take_shot,
)
from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.learning import STRAIGHT, load_model
from pioneer_push_predictor.predictors import PredictorResources, PushQuery, build_predictor
from pioneer_push_predictor.predictors.learned import ProductOfExperts
from pioneer_push_predictor.predictors.physics import NominalCheck
from pioneer_push_predictor.robot import Link
from pioneer_push_predictor.sim import World, load_object


@pytest.fixture(scope="module")
def cube_query():
    world = World(load_object("training_cube"))
    shot = take_shot(world, object_pose_on_ground(world, 1.1, 0.1, 0.3), 0.1, 4)
    link_pose = full_contact_link_pose(world, shot, Link.FRONT)
    return PushQuery(shot.features, Link.FRONT, link_pose, STRAIGHT)


@pytest.fixture(scope="module")
def model():
    return load_model(shipped_model_path())


def test_the_check_pushes_the_reconstructed_cube_forward(cube_query):
    final = NominalCheck().final(cube_query)
    assert final is not None
    start = cube_query.features.object_pose
    moved = np.linalg.norm(final[:2] - start[:2])
    # A straight push of 0.4 m carries a cube a good part of that (not nothing, not more).
    assert 0.1 < moved < 0.45


def test_the_learned_density_is_widened_by_the_checks_disagreement(model, cube_query):
    ro3oe = build_predictor("ro3oe", PredictorResources(model=model))
    pred = ro3oe.predict(cube_query, np.random.default_rng(0))
    assert pred.check_distance is not None and pred.check_distance >= 0.0
    assert pred.notes["check_distance"] == f"{pred.check_distance:.4f}"
    # The same search without the check: covariances narrower by exactly the widening.
    flat = ro3oe.experts[0]
    unchecked = ProductOfExperts(flat.predictor, flat.num_env_contacts).predict(
        cube_query, np.random.default_rng(0)
    )
    factor = flat.predictor.density.check_inflation(pred.check_distance)
    assert factor > 1.0
    assert np.allclose(pred.covariances, factor * unchecked.covariances)
    assert np.allclose(pred.object_poses, unchecked.object_poses)


def test_a_shot_without_a_shape_gets_the_calibrations_missing_check(model, cube_query):
    # Three features do not reconstruct: no check, the calibration's fallback widening.
    few = cube_query.features
    idx = np.arange(3)
    features = SurfaceFeatures(few.poses[idx], few.curvatures[idx], few.object_pose, few.points)
    query = dataclasses.replace(cube_query, features=features)
    assert NominalCheck().final(query) is None
    # The shipped calibration widens such a push as much as a far-off check (its
    # validation pushes' 90th percentile), not as a check that agreed.
    cal = model.settings.calibration
    assert cal.check_missing > 0.01
    assert cal.check_inflation(None) == cal.check_inflation(cal.check_missing) > 2.0


def test_the_check_keeps_only_the_newest_compiled_shapes():
    # Each compiled shape holds a MuJoCo model and data (about 2 MB): a predictor node that
    # sees a new shot every few seconds must not keep them all.
    world = World(load_object("training_cube"))
    check = NominalCheck()
    for yaw in (0.1, 0.5, 0.9):
        shot = take_shot(world, object_pose_on_ground(world, 1.1, 0.0, yaw), 0.1, 4)
        link_pose = full_contact_link_pose(world, shot, Link.FRONT)
        assert check.final(PushQuery(shot.features, Link.FRONT, link_pose, STRAIGHT)) is not None
    assert len(check.physics._ensembles) == check.physics.ensembles_kept == 2
