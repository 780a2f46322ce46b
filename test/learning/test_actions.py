"""Action-conditioned motion models: ranges, weights over actions, motion scaling against
the synthetic carry rule, refusals, files, and the paper's predictors left discrete."""

from dataclasses import replace

import numpy as np
import pytest

from pioneer_push_predictor.geometry import compose
from pioneer_push_predictor.learning import (
    ACTION_RANGES,
    STRAIGHT,
    TURN_LEFT,
    TURN_RIGHT,
    Action,
    ActionBandwidths,
    ActionMotionModel,
    ActionRange,
    LearningError,
    MotionModelAt,
    PushPredictor,
    TrainingPush,
    action_models,
    discrete_model,
    find_motion_model,
    load_model,
    object_displacement,
    save_model,
    train_action_motion_models,
    with_action_bandwidths,
)
from pioneer_push_predictor.learning.actions import merge_action_models
from pioneer_push_predictor.learning.synthetic import carry_push, synthetic_cube_shot
from pioneer_push_predictor.predictors import PredictorResources, PushQuery, build_predictor
from pioneer_push_predictor.robot import Link

DEG = np.pi / 180.0


@pytest.fixture(scope="module")
def conditioned(synthetic):
    """The synthetic model (the paper's five actions) with action-conditioned models over
    the default ranges merged from its discrete ones."""
    model = synthetic[0]
    merged = merge_action_models(
        model.motion_models, ACTION_RANGES, ActionBandwidths(),
        model.contact_models, model.environment_model,
    )  # fmt: skip
    return replace(model, motion_models=model.motion_models + tuple(merged))


def test_ranges_hold_the_papers_actions_and_sample_inside():
    for action in (STRAIGHT, TURN_LEFT, TURN_RIGHT):
        assert ACTION_RANGES[Link.FRONT].contains(action)
    assert ACTION_RANGES[Link.SIDE].contains(TURN_LEFT)
    assert not ACTION_RANGES[Link.SIDE].contains(TURN_RIGHT)
    r = ActionRange()
    drawn = np.array(r.sample(500, rng=0))
    assert all(r.contains(a) for a in drawn)
    # log-uniform speed: as many pushes below the geometric mean as above it
    assert abs(np.mean(drawn[:, 0] < np.sqrt(0.05 * 0.30)) - 0.5) < 0.08
    assert ActionRange.of_actions([STRAIGHT, TURN_LEFT]).turn_rate == (0.0, 10 * DEG)
    assert r.describe() == "vx 0.05..0.3 m/s, wz -20..20 deg/s, 1..6 s"
    with pytest.raises(LearningError, match="speed range must be above 0"):
        ActionRange(speed=(0.0, 0.3))
    with pytest.raises(LearningError, match="low <= high"):
        ActionRange(duration=(5.0, 1.0))


def test_exact_actions_stay_discrete_others_fall_back(conditioned):
    models = conditioned.motion_models
    exact = find_motion_model(models, Link.FRONT, STRAIGHT, "robot")
    assert not isinstance(exact, (ActionMotionModel, MotionModelAt))
    other = find_motion_model(models, Link.FRONT, Action(0.12, 3 * DEG, 2.5), "environment")
    assert isinstance(other, MotionModelAt) and other.kind == "environment"
    with pytest.raises(LearningError, match=r"outside the trained range \(vx 0.05..0.3 m/s"):
        find_motion_model(models, Link.FRONT, Action(0.5, 0.0, 3.0), "robot")
    with pytest.raises(LearningError, match=r"wz 0..20 deg/s"):
        find_motion_model(models, Link.SIDE, Action(0.1, -5 * DEG, 3.0), "robot")
    # Without action-conditioned models the old refusal lists the trained actions.
    with pytest.raises(LearningError, match=r"known: vx=0.1 m/s, wz=-10 deg/s"):
        find_motion_model(discrete_model(conditioned).motion_models, Link.FRONT,
                          Action(0.2, 0.0, 4.0), "robot")  # fmt: skip


def test_weights_follow_the_nearer_action(conditioned):
    ro = find_motion_model(conditioned.motion_models, Link.FRONT, Action(0.1, 8 * DEG, 4.0),
                           "robot")  # fmt: skip
    w = np.exp(ro.conditional_log_weights(ro.model.u[0], ro.model.r[0]))
    assert w.sum() == pytest.approx(1.0)
    turn = ro.model.actions[:, 1]
    assert w[np.isclose(turn, 10 * DEG)].sum() > 0.9
    assert w[np.isclose(turn, -10 * DEG)].sum() < 1e-3


@pytest.mark.parametrize("scaling, tolerance", [(1.0, 0.02), (0.0, None)])
def test_motion_scaling_follows_the_carry_rule(conditioned, scaling, tolerance):
    """A 2.5 s straight push predicted from 4 s kernels: scaled along their screws the
    kernels land where the carry rule puts the object; unscaled they overshoot."""
    model = replace(conditioned, motion_models=with_action_bandwidths(
        conditioned.motion_models, ActionBandwidths(scaling=scaling)))  # fmt: skip
    features, pose = synthetic_cube_shot(3)
    predictor = PushPredictor(model)
    link_pose = predictor.query_poses(features, "front", 1).link_poses[0]
    action = Action(0.1, 0.0, 2.5)
    pred = predictor.predict(features, action, link="front", link_pose=link_pose, rng=0)
    final = compose(object_displacement(pred), pose)
    truth = carry_push(link_pose, "front", pose, *action, 0.25)
    error = np.linalg.norm(final[:, :2] - truth[:2], axis=1).mean()
    if tolerance is not None:
        assert error < tolerance
    else:
        assert error > 0.1  # the 4 s kernels' 0.38 m against the truth's 0.23 m


def test_round_trip_keeps_action_models(conditioned, tmp_path):
    loaded = load_model(save_model(conditioned, tmp_path / "m.npz"))
    a, b = action_models(conditioned.motion_models), action_models(loaded.motion_models)
    assert len(a) == len(b) == 4
    for x, y in zip(a, b, strict=True):
        assert x.action_range == y.action_range and x.action_bandwidths == y.action_bandwidths
        np.testing.assert_array_equal(x.actions, y.actions)
    features, _ = synthetic_cube_shot(4)
    action = Action(0.2, -7 * DEG, 3.0)
    p = [PushPredictor(m).predict(features, action, link="front", num_env_contacts=3, rng=2)
         for m in (conditioned, loaded)]  # fmt: skip
    np.testing.assert_array_equal(p[0].object_poses, p[1].object_poses)


def test_papers_predictors_keep_to_the_trained_actions(conditioned):
    features, _ = synthetic_cube_shot(5)
    resources = PredictorResources(model=conditioned)
    link_pose = PushPredictor(conditioned).query_poses(features, "front", 1).link_poses[0]
    query = PushQuery.make(features, "front", link_pose, Action(0.15, 0.0, 3.0))
    rng = np.random.default_rng(0)
    assert len(build_predictor("ro3oe", resources).predict(query, rng)) > 0
    with pytest.raises(LearningError, match=r"known: vx=0\.1 m/s"):
        build_predictor("ro3oe_paper", resources).predict(query, rng)


def test_training_refuses_pushes_it_cannot_use(synthetic):
    model, pushes = synthetic[0], synthetic[1][:4]
    back = [replace(pushes[0], action=Action(-0.1, 0.0, 4.0))]
    with pytest.raises(LearningError, match="speed > 0"):
        train_action_motion_models(back, model.contact_models)
    narrow = {Link.FRONT: ActionRange(speed=(0.2, 0.3)), Link.SIDE: ActionRange()}
    with pytest.raises(LearningError, match=r"outside the range vx 0.2..0.3"):
        train_action_motion_models(pushes, model.contact_models, ranges=narrow)


def test_trained_from_pushes_each_kernel_keeps_its_action(synthetic):
    model, pushes = synthetic[0], synthetic[1]
    front = [p for p in pushes if p.link is Link.FRONT][:12]
    varied = [replace(p, action=Action(0.05 + 0.01 * i, 0.0, 1.0 + 0.25 * i))
              for i, p in enumerate(front)]  # fmt: skip
    assert isinstance(varied[0], TrainingPush)
    trained = train_action_motion_models(
        varied, model.contact_models, model.environment_model, rng=0
    )
    ro, oe = (m for m in trained)
    assert ro.kind == "robot" and len(ro) == 12 and oe.kind == "environment" and len(oe) == 60
    np.testing.assert_allclose(ro.actions, np.array([p.action for p in varied]))
    np.testing.assert_allclose(oe.actions[::5], ro.actions)
    assert ro.action_range == ActionRange.of_actions([p.action for p in varied])


def test_flat_curved_leaves_an_untrained_action_to_the_flat_set(conditioned):
    """The curved set has only discrete models: chosen for a push whose action it was not
    trained on, the flat set (with the action-conditioned models) predicts instead."""
    from pioneer_push_predictor.predictors.learned import FlatCurved

    unfamiliar = {  # flat contacts the cube's surface does not look like: curved is chosen
        lk: replace(cm, r=cm.r + np.array([0.05, 0.0]))
        for lk, cm in conditioned.contact_models.items()
    }
    flat = replace(conditioned, contact_models=unfamiliar)
    pair = FlatCurved((PushPredictor(flat), PushPredictor(discrete_model(conditioned))), 0)
    features, _ = synthetic_cube_shot(5)
    link_pose = PushPredictor(conditioned).query_poses(features, "front", 1).link_poses[0]
    rng = np.random.default_rng(0)
    trained = pair.predict(PushQuery.make(features, "front", link_pose, STRAIGHT), rng)
    assert trained.notes["model_set"] == "curved"
    query = PushQuery.make(features, "front", link_pose, Action(0.15, 0.0, 3.0))
    assert not pair.experts[1].answers(query) and pair.experts[0].answers(query)
    assert pair.predict(query, rng).notes["model_set"] == "flat"


def test_the_improved_curved_set_predicts_without_oe_experts(conditioned):
    """RO+kOE's curved set uses CURVED_ENV_CONTACTS OE experts (validation: fewer is
    better there); the flat set keeps k; the paper's f+c keeps k on both."""
    from pioneer_push_predictor.predictors.learned import CURVED_ENV_CONTACTS, FlatCurved, improved

    searches = (PushPredictor(conditioned), PushPredictor(discrete_model(conditioned)))
    pair = improved(searches, 3)
    assert isinstance(pair, FlatCurved)
    assert [e.num_env_contacts for e in pair.experts] == [3, min(3, CURVED_ENV_CONTACTS)]
    assert [e.num_env_contacts for e in FlatCurved(searches, 3).experts] == [3, 3]


def test_files_without_action_models_stay_version_2(conditioned, tmp_path):
    """Readers of version 2 load a model without action-conditioned models."""
    import json

    for model, version in ((conditioned, 3), (discrete_model(conditioned), 2)):
        path = save_model(model, tmp_path / f"v{version}.npz")
        with np.load(path) as data:
            assert json.loads(str(data["meta"]))["format_version"] == version
        assert len(load_model(path).motion_models) == len(model.motion_models)


@pytest.mark.parametrize("name", ["ro3oe", "ro3oe_paper"])
def test_trained_actions_predict_as_without_action_models(conditioned, name):
    """At a trained action the discrete models answer: the same predictions, bit for bit,
    as the model without its action-conditioned models."""
    features, _ = synthetic_cube_shot(6)
    link_pose = PushPredictor(conditioned).query_poses(features, "side", 1).link_poses[0]
    query = PushQuery.make(features, "side", link_pose, TURN_LEFT)
    p = [
        build_predictor(name, PredictorResources(model=m)).predict(query, np.random.default_rng(3))
        for m in (conditioned, discrete_model(conditioned))
    ]
    np.testing.assert_array_equal(p[0].object_poses, p[1].object_poses)
    np.testing.assert_array_equal(p[0].log_likelihoods, p[1].log_likelihoods)


def test_familiarity_threshold_in_blocks_equals_the_full_one(conditioned):
    """Below FAMILIARITY_QUERIES kernels the blocked leave-one-out support is the discrete
    models' full-matrix one."""
    from pioneer_push_predictor.learning import MotionModel
    from pioneer_push_predictor.learning.actions import FAMILIARITY_BLOCK, FAMILIARITY_QUERIES

    oe = next(m for m in action_models(conditioned.motion_models) if m.kind == "environment")
    assert FAMILIARITY_BLOCK < len(oe) <= FAMILIARITY_QUERIES
    full = MotionModel._familiar_support.func(oe)  # type: ignore[attr-defined]
    assert oe._familiar_support == pytest.approx(full, rel=1e-12, abs=1e-9)
    scaled = replace(oe, bandwidths=replace(oe.bandwidths, familiarity_scale=1.0))
    i = len(oe) // 2
    c = None if oe.context is None else oe.context[i]
    near = scaled.familiarity_weight(oe.u[i], oe.r[i], c)
    far = scaled.familiarity_weight(oe.u[i], oe.r[i] + 0.05, c)
    assert far < near  # an unfamiliar curvature speaks with less weight


def test_stored_familiarity_references_predict_the_same(conditioned, tmp_path):
    """The familiarity references stored at training time come back from the file and give
    the same predictions of an untrained action as computing them; a reference stored for
    other bandwidths is not used."""
    from pioneer_push_predictor.learning import context_model, with_known_supports

    stored = load_model(save_model(with_known_supports(conditioned), tmp_path / "k.npz"))
    for m in action_models(stored.motion_models):
        assert len(m.known_support) == 2  # own and context bandwidths
    for model in (stored, context_model(stored)):
        for m in action_models(model.motion_models):
            fresh = replace(m, known_support=())
            assert m._familiar_support == fresh._familiar_support
    other = replace(
        action_models(stored.motion_models)[0],
        bandwidths=replace(conditioned.settings.motion.bandwidths, contact_sigma_p=0.05),
    )
    assert other._familiar_support == replace(other, known_support=())._familiar_support
    assert other._familiar_support != action_models(stored.motion_models)[0]._familiar_support
    features, _ = synthetic_cube_shot(6)
    link_pose = PushPredictor(conditioned).query_poses(features, "front", 1).link_poses[0]
    query = PushQuery.make(features, "front", link_pose, Action(0.15, 7 * DEG, 3.0))
    p = [
        build_predictor("ro3oe", PredictorResources(model=m)).predict(
            query, np.random.default_rng(4)
        )
        for m in (conditioned, stored)
    ]
    np.testing.assert_array_equal(p[0].object_poses, p[1].object_poses)
    np.testing.assert_array_equal(p[0].log_likelihoods, p[1].log_likelihoods)


def test_the_density_widens_at_untrained_actions_only(conditioned, tmp_path):
    """The calibrated covariances of an untrained action are ``k(a)`` times those of the
    same model without the widening; at a trained action they are the same; the
    predictions themselves do not change; the widening survives the model file."""
    from pioneer_push_predictor.learning import DensityCalibration, trained_exactly

    plain = DensityCalibration(1.0, 0.002, 0.02)
    wide = replace(plain, untrained_action_factor=4.0, untrained_travel_exponent=1.5)
    models = [replace(conditioned, settings=replace(conditioned.settings, calibration=c))
              for c in (plain, wide)]  # fmt: skip
    models[1] = load_model(save_model(models[1], tmp_path / "wide.npz"))
    assert models[1].settings.calibration == wide and models[1].settings.ro_calibration is None
    features, _ = synthetic_cube_shot(6)
    link_pose = PushPredictor(conditioned).query_poses(features, "front", 1).link_poses[0]
    untrained = Action(0.2, 0.0, 4.0)  # 0.8 m: k = 4 · 2^1.5
    assert trained_exactly(conditioned.motion_models, Link.FRONT, STRAIGHT, "robot")
    assert not trained_exactly(conditioned.motion_models, Link.FRONT, untrained, "robot")
    for action, k in ((STRAIGHT, 1.0), (untrained, 4.0 * 2.0**1.5)):
        query = PushQuery.make(features, "front", link_pose, action)
        p = [build_predictor("ro", PredictorResources(model=m)).predict(
                 query, np.random.default_rng(2)) for m in models]  # fmt: skip
        np.testing.assert_array_equal(p[0].object_poses, p[1].object_poses)
        np.testing.assert_allclose(p[1].covariances, k * p[0].covariances, rtol=1e-9)


def test_an_ro_calibration_survives_the_model_file_and_is_ros_alone(conditioned, tmp_path):
    from pioneer_push_predictor.learning import DensityCalibration

    shared, own = DensityCalibration(2.0, 0.01, 0.02), DensityCalibration(0.5, 0.001, 0.005)
    settings = replace(conditioned.settings, calibration=shared, ro_calibration=own)
    model = load_model(save_model(replace(conditioned, settings=settings), tmp_path / "m.npz"))
    assert model.settings.ro_calibration == own and model.settings.calibration == shared
    assert model.settings.calibration_for(0) == own
    assert model.settings.calibration_for(3) == model.settings.calibration_for(5) == shared
