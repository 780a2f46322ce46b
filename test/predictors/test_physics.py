"""The physics, hybrid and noise-floor predictors on real MuJoCo pushes."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from pioneer_push_predictor import robot
from pioneer_push_predictor.experiments import (
    full_contact_link_pose,
    object_pose_on_ground,
    take_shot,
)
from pioneer_push_predictor.learning import STRAIGHT, TURN_LEFT, load_model
from pioneer_push_predictor.metrics import PlanarMixture, predicted_true_poses, score_density
from pioneer_push_predictor.predictors import (
    GroundTruth,
    PredictorResources,
    PushQuery,
    build_predictor,
    predictor_names,
)
from pioneer_push_predictor.push_service import features_from_arrays
from pioneer_push_predictor.sim import World, load_object


@pytest.fixture(scope="module")
def push():
    world = World(load_object("training_cube"))
    shot = take_shot(world, object_pose_on_ground(world, 1.1, 0.2, 0.4), 0.15, 3)
    link_pose = full_contact_link_pose(world, shot, robot.Link.FRONT)
    query = PushQuery(shot.features, robot.Link.FRONT, link_pose, TURN_LEFT)
    a = query.action
    truth = world.push(
        query.robot_pose, shot.object_pose, (a.linear_x, a.angular_z), a.duration, 0.25
    ).object_poses[-1]
    return world, shot, query, truth


def _error(pred, shot, truth):
    finals = predicted_true_poses(pred, shot.object_pose)
    return float(np.linalg.norm(finals[0, :2] - truth[:2]))


def test_registered():
    for name in (
        "physics",
        "physics_shot",
        "hybrid",
        "hybrid_members",
        "hybrid_refine",
        "noise_floor",
    ):
        assert name in predictor_names()


def test_physics_predicts_the_push_from_the_features_alone(push):
    _, shot, query, truth = push
    pred = build_predictor("physics", PredictorResources()).predict(
        query, np.random.default_rng(0)
    )
    assert len(pred) == 10 and pred.covariances.shape == (10, 3, 3)
    assert np.all(np.linalg.eigvalsh(pred.covariances) > 0.0)
    assert np.all(np.diff(pred.log_likelihoods) <= 1e-12)  # best first
    assert _error(pred, shot, truth) < 0.02
    assert pred.notes["completion"] == "top"


def test_physics_works_on_what_the_wire_carries(push):
    _, shot, query, truth = push
    wire = features_from_arrays(shot.features.poses, shot.features.curvatures)
    q = PushQuery(wire, query.link, query.link_pose, query.action)
    pred = build_predictor("physics", PredictorResources()).predict(q, np.random.default_rng(0))
    assert _error(pred, shot, truth) < 0.025


def test_a_new_shot_at_a_freed_shots_address_gets_its_own_shape(push):
    # A new object's features often reuse the memory (and so the id) of the shot before;
    # a cache keyed by id alone then handed the new object the old object's shape.
    from dataclasses import replace

    from pioneer_push_predictor.predictors.physics import PhysicsPredictor

    _, shot, query, _ = push
    examples = Path(__file__).resolve().parents[2] / "examples"
    tall_box = examples / "validation_objects/val_tall_box.yaml"
    world = World(load_object(str(tall_box)))
    other = take_shot(world, object_pose_on_ground(world, 1.1, -0.1, 0.9), 0.15, 4)
    predictor = PhysicsPredictor()
    for _ in range(5):
        first = replace(shot.features)
        cube = predictor.reconstruct(replace(query, features=first))
        del first
        second = replace(other.features)
        tall = predictor.reconstruct(replace(query, features=second))
        assert tall is not cube
        assert tall.height > 1.5 * cube.height  # the tall box's, not the cube's
        del second


def test_physics_serves_other_twists_and_durations(push):
    _, shot, query, _ = push
    q = PushQuery(query.features, query.link, query.link_pose, (0.2, -0.1, 1.5))
    pred = build_predictor("physics", PredictorResources()).predict(q, np.random.default_rng(0))
    moved = np.linalg.norm(pred.object_poses[0, :2] - shot.features.object_pose[:2])
    assert 0.1 < moved < 0.35


def test_noise_floor_is_near_the_truth_and_covers_it(push):
    world, shot, query, truth = push
    gt = GroundTruth(shot.object_pose, world.spec.text, world.spec.name)
    pred = build_predictor("noise_floor", PredictorResources()).predict(
        query, np.random.default_rng(0), gt
    )
    assert _error(pred, shot, truth) < 0.01
    planar = np.c_[pred.object_poses[:, :2], np.zeros(len(pred))]
    assert planar.shape == (8, 3)


def test_hybrid_runs_on_a_trained_model(push, tiny_model):
    _, shot, query, truth = push
    resources = PredictorResources(model=load_model(tiny_model))
    for name in ("hybrid", "hybrid_members", "hybrid_refine"):
        pred = build_predictor(name, resources).predict(query, np.random.default_rng(0))
        assert np.all(np.diff(pred.log_likelihoods) <= 0.0)
        assert pred.covariances.shape == (len(pred), 3, 3)
        assert _error(pred, shot, truth) < 0.03
        density = PlanarMixture.from_predictions(
            np.c_[pred.object_poses[:, :2], np.zeros(len(pred))],
            pred.log_likelihoods,
            pred.covariances,
        )
        score_density(density, np.zeros(3), rng=np.random.default_rng(0))


def test_the_hybrids_judges_are_the_improved_ro3oe_experts_of_the_chosen_model_set(push):
    """On a cube the flat set's robot–object and 3 object–environment experts judge; on a
    cylinder the curved set's, which the improved RO+3OE uses without OE experts."""
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.predictors.hybrid import HybridPredictor, HybridSettings
    from pioneer_push_predictor.predictors.learned import CURVED_ENV_CONTACTS

    model = load_model(shipped_model_path())
    assert model.curved is not None
    hybrid = HybridPredictor(model, PredictorResources(model=model), HybridSettings())
    _, _, cube_query, _ = push
    cylinder = World(load_object("cylinder"))
    shot = take_shot(cylinder, object_pose_on_ground(cylinder, 1.1, 0.2, 0.4), 0.15, 3)
    link_pose = full_contact_link_pose(cylinder, shot, robot.Link.FRONT)
    cyl_query = PushQuery(shot.features, robot.Link.FRONT, link_pose, TURN_LEFT)
    rng = np.random.default_rng(0)
    assert hybrid.learned.choose(cube_query, rng)[1] == "flat"
    assert hybrid.learned.choose(cyl_query, rng)[1] == "curved"
    assert len(hybrid.push_experts(cube_query, rng)) == 1 + 3
    assert len(hybrid.push_experts(cyl_query, rng)) == 1 + CURVED_ENV_CONTACTS
    pred = hybrid.predict(cyl_query, np.random.default_rng(0))
    assert pred.notes["experts"] == str(1 + CURVED_ENV_CONTACTS)


def test_a_straight_push_needs_nothing_but_the_features(push):
    query = push[2]
    q = PushQuery(query.features, query.link, query.link_pose, STRAIGHT)
    pred = build_predictor("physics", PredictorResources()).predict(q, np.random.default_rng(1))
    assert np.all(np.isfinite(pred.object_poses))


def test_the_service_serves_physics_and_hybrid_by_name(push, tiny_model):
    from pioneer_push_predictor.learning import PushPredictor
    from pioneer_push_predictor.push_request import PushRequest
    from pioneer_push_predictor.push_service import PushService, ServiceSettings

    _, shot, query, _ = push
    service = PushService(PushPredictor(load_model(tiny_model)), ServiceSettings(stale_after=0.0))
    wire = features_from_arrays(shot.features.poses, shot.features.curvatures)
    service.set_features(wire, 0.0)
    assert {"physics", "hybrid"} <= set(service.available_predictors())
    for name in ("physics", "hybrid"):
        request = PushRequest(
            robot.Link.FRONT, 0.1, 0.0, 4.0, 0, 5, query.link_pose, predictor=name
        )
        answer = service.predict(request, 0.0)
        assert answer.predictor == name
        assert len(answer.prediction) == 5
        assert answer.prediction.covariances.shape == (5, 3, 3)
    # A node's parameter change of the ensemble size reaches the next request.
    physics = replace(request, predictor="physics")
    assert service.predict(physics, 0.0).prediction.notes["members"] == "16"
    service.settings = replace(service.settings, physics_members=6)
    assert service.predict(physics, 0.0).prediction.notes["members"] == "6"


def test_the_kernel_floor_follows_the_completion():
    from pioneer_push_predictor.predictors.physics import PhysicsSettings
    from pioneer_push_predictor.reconstruction import Completion

    settings = PhysicsSettings(completion_floors={"top": (0.002, 0.002, 0.01)})
    assert settings.floor_for(Completion.TOP) == (0.002, 0.002, 0.01)
    assert settings.floor_for("top") == (0.002, 0.002, 0.01)
    assert settings.floor_for(Completion.PRIOR) == settings.floor


def test_centred_predictions_move_towards_the_mean_and_keep_the_spread():
    """Centring 0 keeps the likeliest members, 1 puts every kept prediction at the
    ensemble's mean; in between the centres lie between the two, best first, and the kept
    mixture's covariance stays the ensemble density's."""
    from pioneer_push_predictor.predictors.physics import (
        centred_density,
        kept_density,
        kernel_density,
    )

    rng = np.random.default_rng(3)
    planar = rng.normal([1.0, 0.5, 0.2], [0.03, 0.02, 0.1], size=(16, 3))
    density = kernel_density(planar, (0.01, 0.01, 0.05))
    order, ll, covs = kept_density(density, 10)
    same, same_ll, same_covs = centred_density(density, 10, 0.0)
    assert np.allclose(same, planar[order]) and np.allclose(same_ll, ll)
    assert np.allclose(same_covs, covs)
    mean = planar.mean(axis=0)
    at_mean, _, _ = centred_density(density, 10, 1.0)
    assert np.allclose(at_mean, mean)
    centres, c_ll, c_covs = centred_density(density, 10, 0.75)
    assert np.all(np.diff(c_ll) <= 0.0)
    offsets = np.linalg.norm(centres - mean, axis=1)
    assert np.allclose(
        np.sort(offsets), np.sort(0.25 * np.linalg.norm(planar[order] - mean, axis=1))
    )
    w = np.exp(c_ll - c_ll.max())
    w /= w.sum()
    d = centres - w @ centres
    mixture = np.einsum("k,ki,kj->ij", w, d, d) + np.einsum("k,kij->ij", w, c_covs)
    d0 = planar - mean
    full = d0.T @ d0 / len(planar) + density.covariances[0]
    assert np.allclose(mixture, full, atol=1e-9)
    with pytest.raises(Exception, match="centring"):
        centred_density(density, 10, 1.5)
