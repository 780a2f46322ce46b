"""PushService on its own (no ROS): the latest object, refusals with their status, answers.

A real model (the tiny training set's, trained in the MuJoCo world) and a real MuJoCo shot
of the cuboid, which the model never saw."""

from __future__ import annotations

import threading
from dataclasses import replace

import numpy as np
import pytest

from pioneer_push_predictor.features import extract_features
from pioneer_push_predictor.geometry import compose, make_pose, quat_from_yaw
from pioneer_push_predictor.learning import (
    BaselinePredictor,
    PredictorBudget,
    PushPredictor,
    load_model,
)
from pioneer_push_predictor.push_request import RequestError, Status, validate_request
from pioneer_push_predictor.push_service import (
    PredictionError,
    PushService,
    ServiceSettings,
    features_from_arrays,
)
from pioneer_push_predictor.robot import LINK_Z_CENTRE, Link
from pioneer_push_predictor.sim import World, viewing_pose

#: A small search, so that each prediction takes a fraction of a second.
BUDGET = PredictorBudget(candidates=8, samples_per_candidate=5, iterations=5, keep=4)
#: The clock of the tests (s); the features are stamped STAMP.
STAMP = 100.0

STRAIGHT = dict(
    link="front", linear=[0.1, 0.0, 0.0], angular=[0.0, 0.0, 0.0], duration=4.0,
    num_env_contacts=0, num_predictions=3, use_link_pose=False, link_pose=None,
)  # fmt: skip


def _request(**changes):
    return validate_request(**{**STRAIGHT, **changes})


@pytest.fixture(scope="module")
def features():
    """The cuboid 1.2 m ahead, one MuJoCo shot, as the node would receive it (poses and
    curvatures only; the object pose estimated from them), stamped STAMP."""
    world = World.from_object("cuboid")
    pose = make_pose([1.2, 0.0, world.spec.rest_height], quat_from_yaw(0.2))
    world.place(viewing_pose(pose, heading=0.0), pose, 0.25)
    shot = extract_features(world.depth_cloud(2), world.camera_pose(), rng=2)
    return features_from_arrays(shot.poses, shot.curvatures, STAMP)


@pytest.fixture(scope="module")
def predictor(tiny_model):
    return PushPredictor(load_model(tiny_model), BUDGET)


@pytest.fixture
def service(predictor, features):
    s = PushService(predictor, ServiceSettings(seed=4))
    s.set_features(features, STAMP + 0.5, tag="header")
    return s


def test_without_a_model_every_answer_says_which_is_missing(features):
    s = PushService(None, no_model_reason="no model at /x.npz; train one")
    s.set_features(features, STAMP)
    assert not s.has_model and s.available_predictors() == ()
    with pytest.raises(PredictionError, match=r"no model at /x\.npz") as info:
        s.predict(_request(), STAMP)
    assert info.value.status is Status.NO_MODEL
    with pytest.raises(PredictionError) as info:
        s.query_poses(s.latest, 3)
    assert info.value.status is Status.NO_MODEL


def test_no_object_and_stale_object_are_refused(predictor, features):
    s = PushService(predictor, ServiceSettings(stale_after=10.0))
    with pytest.raises(RequestError, match="no object seen yet") as info:
        s.predict(_request(), STAMP)
    assert info.value.status is Status.NO_OBJECT
    first = s.set_features(features, STAMP)
    second = s.set_features(features, STAMP + 1.0, tag="second")
    assert (first.number, second.number) == (1, 2) and s.latest is second
    with pytest.raises(RequestError, match=r"seen 10\.5 s ago, more than stale_after") as info:
        s.current_object(STAMP + 10.5)  # the age counts from the cloud's stamp
    assert info.value.status is Status.STALE_OBJECT
    assert s.current_object(STAMP + 9.5) is second
    never = PushService(predictor, ServiceSettings(stale_after=0.0))
    never.set_features(features, STAMP)
    assert never.current_object(STAMP + 1e6).number == 1


def test_answer_of_the_learned_predictor(service, features):
    answer = service.predict(_request(), STAMP + 1.0)
    p = answer.prediction
    assert answer.predictor == "ro" and answer.link is Link.FRONT and len(answer) == 3
    assert answer.seen.tag == "header" and answer.seen.number == 1
    np.testing.assert_array_equal(answer.object_pose, features.object_pose)
    np.testing.assert_array_equal(answer.object_poses, p.object_poses)
    assert np.all(np.diff(p.log_likelihoods) <= 0.0)  # best first
    # final = W ∘ initial for the frame the answer is about.
    np.testing.assert_allclose(
        compose(answer.motions, answer.object_pose[None]), answer.object_poses, atol=1e-9
    )
    # The object moves ahead of the robot (0.1 m/s for 4 s straight: about 0.4 m).
    moved = answer.object_poses[0, :2] - answer.object_pose[:2]
    assert 0.05 < np.linalg.norm(moved) < 0.6
    # 6×6 covariances, symmetric positive semi-definite.
    c = answer.covariances
    assert c.shape == (3, 6, 6)
    np.testing.assert_allclose(c, np.swapaxes(c, 1, 2), atol=1e-12)
    assert np.linalg.eigvalsh(c).min() >= -1e-12
    # The start pose is the contact's base pose moved back by ``backoff``.
    s = service.settings
    assert s.start_standoff <= answer.backoff <= s.max_start_backoff
    gap = np.linalg.norm(answer.robot_pose[:2] - p.robot_pose[:2])
    np.testing.assert_allclose(gap, answer.backoff, atol=1e-9)
    # Seeded: the same request on the same object gives the same answer.
    again = service.predict(_request(), STAMP + 2.0)
    np.testing.assert_array_equal(again.object_poses, answer.object_poses)


def test_the_callers_own_object_frame(service, features):
    own = compose(features.object_pose, make_pose([0.05, 0.0, 0.0], quat_from_yaw(0.5)))
    answer = service.predict(_request(use_object_pose=True, object_pose=own), STAMP + 1.0)
    np.testing.assert_allclose(answer.object_pose, own)
    np.testing.assert_allclose(compose(answer.motions, own[None]), answer.object_poses,
                               atol=1e-9)  # fmt: skip
    plain = service.predict(_request(), STAMP + 1.0)
    np.testing.assert_allclose(answer.motions, plain.motions, atol=1e-12)  # same push
    far = own.copy()
    far[0] += 1.0
    with pytest.raises(RequestError, match="more than max_object_pose_distance") as info:
        service.predict(_request(use_object_pose=True, object_pose=far), STAMP + 1.0)
    assert info.value.status is Status.BAD_REQUEST


def test_predictor_choice(service, predictor, features):
    base = service.predict(_request(predictor="baseline"), STAMP + 1.0)
    assert base.predictor == "baseline" and len(base) == 1
    expected = BaselinePredictor().predict(
        base.prediction.action, link=base.link, link_pose=base.link_pose,
        true_object_pose=features.object_pose,
    )  # fmt: skip
    np.testing.assert_allclose(base.object_poses, expected.object_poses)
    assert service.choose_predictor(_request(num_env_contacts=3)).name == "ro3oe"
    named = _request(predictor="ro3oe", num_env_contacts=3)
    assert service.choose_predictor(named).name == "ro3oe"
    with pytest.raises(RequestError, match="contradicts predictor 'ro3oe'"):
        service.choose_predictor(_request(predictor="ro3oe", num_env_contacts=5))
    with pytest.raises(RequestError, match=r"\(0 environment contacts\): send 0, or name"):
        service.choose_predictor(_request(predictor="baseline", num_env_contacts=3))
    with pytest.raises(RequestError, match="unknown predictor 'telepathy'"):
        service.choose_predictor(_request(predictor="telepathy"))
    defaulted = PushService(predictor, ServiceSettings(default_predictor="baseline"))
    assert defaulted.choose_predictor(_request()).name == "baseline"


def test_pushes_the_model_cannot_answer(service, features):
    with pytest.raises(PredictionError, match="no motion model for this push") as info:
        service.predict(_request(linear=[0.2, 0.0, 0.0]), STAMP + 1.0)
    assert info.value.status is Status.UNKNOWN_ACTION
    # A given link pose: 0.8 m short of the object, then right inside it.
    x, y = features.object_pose[:2]
    short = make_pose([x - 0.9, y, LINK_Z_CENTRE], quat_from_yaw(0.0))
    with pytest.raises(RequestError, match="more than max_link_distance") as info:
        service.predict(_request(use_link_pose=True, link_pose=short), STAMP + 1.0)
    assert info.value.status is Status.NO_FEASIBLE_CONTACT
    inside = make_pose([x, y, LINK_Z_CENTRE], quat_from_yaw(0.0))
    with pytest.raises(RequestError, match="overlaps the object"):
        service.predict(_request(use_link_pose=True, link_pose=inside), STAMP + 1.0)


def test_no_ground_contact_is_a_refusal_not_a_failure(predictor, features):
    # The object's lower part hidden (a low obstacle in front, say): no feature near the
    # ground, so no object-environment experts can be drawn.
    keep = features.positions[:, 2] > 0.11  # the candidates lie within 0.1 m of the ground
    high = features_from_arrays(
        features.poses[keep],
        features.curvatures[keep], STAMP,
    )  # fmt: skip
    service = PushService(predictor, ServiceSettings(seed=4))
    service.set_features(high, STAMP + 0.5, tag="header")
    with pytest.raises(PredictionError, match="near the ground") as info:
        service.predict(_request(num_env_contacts=3), STAMP + 1.0)
    assert info.value.status is Status.NO_FEASIBLE_CONTACT


def test_query_poses_of_both_links(service):
    poses = service.query_poses(service.latest, 4)
    assert set(poses) == {Link.FRONT, Link.SIDE}
    for link, q in poses.items():
        assert q.link is link and 1 <= len(q.link_poses) <= 4
        assert np.all(np.diff(q.log_q) <= 0.0)
        np.testing.assert_allclose(q.link_poses[:, 2], LINK_Z_CENTRE, atol=1e-9)


def test_query_poses_give_way_to_a_waiting_prediction(service):
    service._waiting = 1  # a prediction waits for the predictor
    assert service.query_poses_giving_way(service.latest, 4) is None
    service._waiting = 0
    poses = service.query_poses_giving_way(service.latest, 4)
    assert poses is not None and set(poses) == {Link.FRONT, Link.SIDE}
    for link, q in service.query_poses(service.latest, 4).items():
        np.testing.assert_array_equal(q.link_poses, poses[link].link_poses)


def test_answers_on_one_shot_repeat_the_fresh_answer(predictor, service, features):
    """Per-shot memos (start poses, contact candidates, experts) change no answer."""
    request = _request(num_env_contacts=3, link="")
    warm = [service.predict(request, STAMP + 1.0) for _ in range(2)][-1]
    fresh = PushService(PushPredictor(predictor.model, BUDGET), ServiceSettings(seed=4))
    fresh.set_features(replace(features), STAMP + 0.5)
    cold = fresh.predict(request, STAMP + 1.0)
    np.testing.assert_array_equal(warm.robot_pose, cold.robot_pose)
    np.testing.assert_array_equal(warm.object_poses, cold.object_poses)
    np.testing.assert_array_equal(warm.prediction.log_likelihoods,
                                  cold.prediction.log_likelihoods)  # fmt: skip


def test_a_new_object_can_arrive_while_a_prediction_runs(service, features):
    moved = replace(features, stamp=STAMP + 3.0)
    errors: list[BaseException] = []

    def feed() -> None:
        try:
            for k in range(50):
                service.set_features(moved, STAMP + 3.0 + k * 0.01)
        except BaseException as err:  # reported below
            errors.append(err)

    first = service.latest
    thread = threading.Thread(target=feed)
    thread.start()
    answer = service.predict(_request(), STAMP + 3.0)
    thread.join()
    assert not errors
    assert answer.seen.number >= first.number and service.latest.number == first.number + 50


def test_settings_are_checked():
    with pytest.raises(ValueError, match="stale_after must be >= 0"):
        ServiceSettings(stale_after=-1.0)
    with pytest.raises(ValueError, match=r"start_standoff .* must be below max_start_backoff"):
        ServiceSettings(start_standoff=0.1, max_start_backoff=0.05)
    with pytest.raises(ValueError, match="default_predictor must be"):
        ServiceSettings(default_predictor="nope")


def test_any_action_inside_the_trained_range(predictor, features):
    """A model with action-conditioned motion models: the improved predictors answer an
    untrained action inside the range, the paper's refuse it (trained actions only), and an
    action outside the range is refused naming it."""
    from pioneer_push_predictor.learning import ACTION_RANGES, ActionBandwidths
    from pioneer_push_predictor.learning.actions import merge_action_models

    model = predictor.model
    merged = merge_action_models(
        model.motion_models, ACTION_RANGES, ActionBandwidths(), model.contact_models,
        model.environment_model,
    )  # fmt: skip
    conditioned = replace(model, motion_models=model.motion_models + tuple(merged))
    s = PushService(PushPredictor(conditioned, BUDGET), ServiceSettings(seed=4))
    s.set_features(features, STAMP + 0.5, tag="header")
    untrained = dict(linear=[0.15, 0.0, 0.0], angular=[0.0, 0.0, 0.1], duration=3.0)
    answer = s.predict(_request(**untrained, predictor="ro3oe"), STAMP + 1.0)
    assert answer.predictor == "ro3oe" and len(answer.prediction) == 3
    with pytest.raises(PredictionError, match=r"known: vx=0\.1 m/s") as info:
        s.predict(_request(**untrained, predictor="ro_paper"), STAMP + 1.0)
    assert info.value.status is Status.UNKNOWN_ACTION
    with pytest.raises(PredictionError, match=r"outside the trained range \(vx 0.05") as info:
        s.predict(_request(duration=0.5, predictor="ro"), STAMP + 1.0)
    assert info.value.status is Status.UNKNOWN_ACTION


def test_the_covariance_of_a_heavy_tailed_density_covers_core_and_tail(tiny_model, features):
    from pioneer_push_predictor.learning import DensityCalibration

    # The service's improved predictors take the density calibration from the model.
    model = load_model(tiny_model)
    density = DensityCalibration(1.0, 0.01, 0.02, tail_weight=0.2, tail_scale=25.0)
    model = replace(model, settings=replace(model.settings, calibration=density))
    s = PushService(PushPredictor(model, BUDGET), ServiceSettings(seed=4))
    s.set_features(features, STAMP + 0.5)
    answer = s.predict(_request(), STAMP + 1.0)
    assert answer.prediction.density_tail == (0.2, 25.0)
    planar = answer.covariances[:, [0, 1, 5]][:, :, [0, 1, 5]]
    # The mixture (1 − w) N(μ, Σ) + w N(μ, τ Σ) has covariance (1 − w + w τ) Σ.
    np.testing.assert_allclose(planar, (0.8 + 0.2 * 25.0) * answer.prediction.covariances)


def test_prepare_does_the_models_one_time_work_before_the_first_request(tiny_model, features):
    s = PushService(PushPredictor(load_model(tiny_model), BUDGET), ServiceSettings(seed=4))
    assert s.prepare() > 0.0
    searches = s._improved(s._predictor)
    for m in (*s._predictor.model.motion_models, *searches[0].model.motion_models):
        assert "_familiar_support" in vars(m), "the familiarity reference is computed"
    s.set_features(features, STAMP + 0.5)
    assert s.predict(_request(), STAMP + 1.0).predictor == "ro"
    assert PushService(None).prepare() == 0.0


def test_ro_takes_its_own_calibration_and_ro3oe_the_shared_one(tiny_model, features):
    from pioneer_push_predictor.learning import DensityCalibration

    shared = DensityCalibration(1.0, 0.01, 0.02, tail_weight=0.2, tail_scale=25.0)
    own = DensityCalibration(0.5, 0.005, 0.01, tail_weight=0.1, tail_scale=4.0)
    base = load_model(tiny_model)
    for ro_calibration, ro_tail in ((own, (0.1, 4.0)), (None, (0.2, 25.0))):
        settings = replace(base.settings, calibration=shared, ro_calibration=ro_calibration)
        s = PushService(PushPredictor(replace(base, settings=settings), BUDGET),
                        ServiceSettings(seed=4))  # fmt: skip
        s.set_features(features, STAMP + 0.5)
        ro = s.predict(_request(predictor="ro"), STAMP + 1.0)
        ro3oe = s.predict(_request(predictor="ro3oe"), STAMP + 1.0)
        assert ro.prediction.density_tail == ro_tail  # without its own: the shared one
        assert ro3oe.prediction.density_tail == (0.2, 25.0)


def test_an_object_below_the_bumper_is_refused_with_the_reason(predictor):
    # A 3 cm slab: below the bumper's 4 cm lower edge, so no query pose exists; the
    # refusal says why instead of only "no reachable, collision-free ... pose".
    from pioneer_push_predictor.sim.objects import parse_object

    spec = parse_object("type: box\nsize: [0.2, 0.2, 0.03]\nmass: 0.5\n", name="low_slab")
    world = World(spec, (0.15, 0.35))
    pose = make_pose([1.2, 0.0, spec.rest_height], quat_from_yaw(0.2))
    world.place(viewing_pose(pose, heading=0.0), pose, 0.25)
    shot = extract_features(world.depth_cloud(2), world.camera_pose(), rng=2)
    s = PushService(predictor, ServiceSettings(seed=4))
    s.set_features(features_from_arrays(shot.poses, shot.curvatures, STAMP), STAMP, tag="h")
    below = r"below the bumper's lower edge \(0\.04 m\)"
    with pytest.raises(PredictionError, match=below) as info:
        s.predict(_request(), STAMP + 0.5)
    assert info.value.status is Status.NO_FEASIBLE_CONTACT
