"""The PoE predictor recovers a known push rule on the cube and generalises to a cuboid."""

import numpy as np
import pytest

from pioneer_push_predictor.geometry import (
    compose,
    make_pose,
    pose_distance,
    quat_from_yaw,
    yaw_from_quat,
)
from pioneer_push_predictor.learning import (
    STRAIGHT,
    TURN_LEFT,
    TURN_RIGHT,
    Action,
    BaselinePredictor,
    LearningError,
    PredictorBudget,
    PushPredictor,
    object_displacement,
)
from pioneer_push_predictor.learning.synthetic import SYNTHETIC_CAMERA, box_shot, carry_push
from pioneer_push_predictor.metrics.pose import NORMALISATION_LENGTH as L_NORM
from pioneer_push_predictor.robot import Link


def _scene(size, seed):
    size = np.asarray(size, dtype=np.float64)
    pose = make_pose([1.1, 0.15, 0.5 * size[2]], quat_from_yaw(-0.3))
    return box_shot(size, pose, SYNTHETIC_CAMERA, rng=seed), pose


def _d_norm(pred_pose, true_pose):
    d_lin, d_ang = pose_distance(pred_pose, true_pose)
    return d_ang / 2 + d_lin / (2 * L_NORM), d_lin, d_ang


@pytest.mark.parametrize("size", [(0.2, 0.2, 0.2), (0.2, 0.3, 0.3)], ids=["cube", "cuboid"])
def test_predictor_recovers_the_rule_and_beats_the_baseline(synthetic, size):
    model = synthetic[0]
    predictor = PushPredictor(model)
    baseline = BaselinePredictor()
    features, pose = _scene(size, seed=7)
    cases = [(Link.FRONT, a) for a in (STRAIGHT, TURN_LEFT, TURN_RIGHT)]
    cases += [(Link.SIDE, a) for a in (STRAIGHT, TURN_LEFT)]
    ours, base = [], []
    for link, action in cases:
        for k in (0, 3):
            p = predictor.predict(features, action, link=link, num_env_contacts=k, rng=1)
            truth = carry_push(p.link_pose, link, pose, *action, friction=0.25)
            # Apply the predicted world displacement to the true pose (the estimate's
            # orientation is the true one here, its position the centroid of the points).
            best = compose(object_displacement(p)[0], pose)
            d, d_lin, _ = _d_norm(best, truth)
            assert d_lin < 0.05, (link, action, k, d_lin)
            ours.append(d)
            bp = baseline.predict(action, link=link, link_pose=p.link_pose, true_object_pose=pose)
            base.append(_d_norm(bp.object_poses[0], truth)[0])
    assert np.mean(ours) < 0.5 * np.mean(base)
    assert np.mean(ours) < 0.03


def test_prediction_record_and_determinism(synthetic):
    model = synthetic[0]
    features, _ = _scene((0.2, 0.2, 0.2), seed=8)
    predictor = PushPredictor(model)
    a = predictor.predict(features, TURN_LEFT, link="front", num_env_contacts=3, rng=4)
    b = PushPredictor(model).predict(features, TURN_LEFT, link="front", num_env_contacts=3, rng=4)
    np.testing.assert_array_equal(a.object_poses, b.object_poses)
    np.testing.assert_array_equal(a.log_likelihoods, b.log_likelihoods)
    assert len(a) == 10 and np.all(np.diff(a.log_likelihoods) <= 0)
    assert a.environment_frames.shape == (3, 7)
    np.testing.assert_allclose(a.initial_object_pose, features.object_pose)
    np.testing.assert_allclose(compose(a.initial_object_pose, a.motions), a.object_poses)
    # Planar search: height and tilt of the object are kept.
    np.testing.assert_allclose(a.object_poses[:, 2], features.object_pose[2])
    # Best query pose over both links when no link is given.
    c = predictor.predict(features, STRAIGHT, num_predictions=3, rng=0)
    assert c.link in (Link.FRONT, Link.SIDE) and len(c) == 3


def test_many_experts_stay_finite_in_log_space(synthetic):
    model = synthetic[0]
    features, _ = _scene((0.2, 0.3, 0.3), seed=9)
    p = PushPredictor(model).predict(features, TURN_RIGHT, link="front", num_env_contacts=5,
                                     rng=2)  # fmt: skip
    assert np.all(np.isfinite(p.log_likelihoods)) and not np.any(np.isnan(p.object_poses))
    # Discordant experts: a far-off contact pose still yields finite likelihoods.
    odd = p.link_pose.copy()
    odd[3:] = quat_from_yaw(yaw_from_quat(odd[3:]) + 0.6)
    q = PushPredictor(model).predict(features, STRAIGHT, link="front", link_pose=odd,
                                     num_env_contacts=5, rng=2)  # fmt: skip
    assert np.all(np.isfinite(q.log_likelihoods))


def test_se3_search_agrees_with_the_planar_search(synthetic):
    model = synthetic[0]
    features, _ = _scene((0.2, 0.2, 0.2), seed=10)
    budget = PredictorBudget(candidates=30, samples_per_candidate=20, iterations=30)
    p2 = PushPredictor(model, budget).predict(features, STRAIGHT, link="front", rng=3)
    p3 = PushPredictor(model, budget, search="se3").predict(
        features, STRAIGHT, link="front", link_pose=p2.link_pose, rng=3
    )
    d_lin, d_ang = pose_distance(p2.object_poses[0], p3.object_poses[0])
    assert d_lin < 0.02 and d_ang < 0.01


def test_bad_requests_are_refused(synthetic):
    model = synthetic[0]
    features, _ = _scene((0.2, 0.2, 0.2), seed=11)
    predictor = PushPredictor(model)
    with pytest.raises(LearningError, match="needs its link"):
        predictor.predict(features, STRAIGHT, link_pose=features.object_pose)
    with pytest.raises(LearningError, match="no robot motion model"):
        predictor.predict(features, Action(0.3, 0.0, 1.0), link="front")
    with pytest.raises(LearningError, match="num_env_contacts"):
        predictor.predict(features, STRAIGHT, link="front", num_env_contacts=-1)
    with pytest.raises(LearningError, match="budget"):
        PredictorBudget(candidates=0, samples_per_candidate=1, iterations=1)
    with pytest.raises(LearningError, match="search"):
        PushPredictor(model, search="se4")


def test_best_link_skips_a_link_without_query_poses(synthetic, monkeypatch):
    """link='' uses the links that have a pose on the object; it fails only if none has."""
    predictor = PushPredictor(synthetic[0])
    features, _ = _scene((0.2, 0.2, 0.2), seed=7)
    real = predictor.query_poses

    def front_has_none(feats, link, n):
        if link is Link.FRONT:
            raise LearningError("no reachable, collision-free front link pose found")
        return real(feats, link, n)

    monkeypatch.setattr(predictor, "query_poses", front_has_none)
    p = predictor.predict(features, STRAIGHT, rng=0)
    assert p.link is Link.SIDE

    def none_at_all(feats, link, n):
        raise LearningError(f"nothing for {link.value}")

    monkeypatch.setattr(predictor, "query_poses", none_at_all)
    with pytest.raises(LearningError, match=r"no link has a query pose.*front.*side"):
        predictor.predict(features, STRAIGHT, rng=0)


def test_expert_product_equals_the_sum_of_expert_log_densities():
    from pioneer_push_predictor.geometry import random_poses
    from pioneer_push_predictor.learning.predictor import (
        POE_BLOCK,
        ExpertProduct,
        poe_log_likelihood,
    )

    rng = np.random.default_rng(7)
    experts = _random_experts(rng, ((30, 0.01, 200.0), (7, 0.03, 50.0), (12, 0.005, 900.0)))
    m_b = random_poses(rng, (3 * POE_BLOCK + 5,), 0.05)  # several blocks, one partial
    want = poe_log_likelihood(experts, m_b)
    got = ExpertProduct(experts)(m_b)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)
    # About a frame b, of the world poses b ∘ m_b.
    b = random_poses(rng, (), 1.0)
    got = ExpertProduct(experts, b)(compose(b, m_b))
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)


def _random_experts(rng, specs):
    from pioneer_push_predictor.geometry import random_poses
    from pioneer_push_predictor.learning.motion import MotionExpert

    experts = []
    for k, sigma, kappa in specs:
        m = random_poses(rng, (k,), 0.05)
        log_w = rng.normal(size=k)
        log_w -= np.logaddexp.reduce(log_w)
        experts.append(MotionExpert(random_poses(rng, (), 0.1), m[:, :3], m[:, 3:], log_w,
                                    sigma, kappa))  # fmt: skip
    return experts


def test_expert_product_sums_far_candidates_below_their_own_largest_kernel():
    """Candidates whose kernels all lie far below the product's shift (here metres away
    with σ = 5 mm: every kernel below exp(-700)) still score as the plain sum does."""
    from pioneer_push_predictor.geometry import random_poses
    from pioneer_push_predictor.learning.predictor import ExpertProduct, poe_log_likelihood

    rng = np.random.default_rng(11)
    experts = _random_experts(rng, ((20, 0.005, 400.0), (9, 0.02, 100.0)))
    m_b = random_poses(rng, (40,), 0.05)
    m_b[::3, :3] += [1.5, -0.7, 0.2]  # far from every kernel of the σ = 5 mm expert
    want = poe_log_likelihood(experts, m_b)
    assert want[::3].max() < -1000.0  # the far ones are far indeed
    got = ExpertProduct(experts)(m_b)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)


def test_a_vetoing_expert_costs_at_most_its_veto():
    """A floored expert's log density never falls more than its veto below its bound, the
    product evaluates the floor as the plain sum does, and no floor is the paper's sum."""
    from dataclasses import replace

    from pioneer_push_predictor.geometry import random_poses
    from pioneer_push_predictor.learning.predictor import ExpertProduct, poe_log_likelihood

    rng = np.random.default_rng(5)
    experts = _random_experts(rng, ((20, 0.005, 400.0), (9, 0.02, 100.0)))
    m_b = random_poses(rng, (40,), 0.05)
    m_b[::2, :3] += [0.3, 0.1, 0.0]  # far from every kernel: a veto without a floor
    plain = poe_log_likelihood(experts, m_b)
    floored = [experts[0], replace(experts[1], veto=8.0)]
    want = poe_log_likelihood(floored, m_b)
    np.testing.assert_allclose(ExpertProduct(floored)(m_b), want, rtol=1e-12, atol=1e-9)
    second = floored[1].floored_log_density(m_b)
    assert second.min() >= floored[1].log_bound() - 8.0 - 1e-9
    assert (want >= plain - 1e-9).all() and (want[::2] > plain[::2] + 50.0).all()
    np.testing.assert_array_equal(ExpertProduct(experts)(m_b), ExpertProduct(
        [replace(x, veto=float("inf")) for x in experts])(m_b))  # fmt: skip


def test_predictor_keeps_expert_products_by_their_experts(monkeypatch):
    import pioneer_push_predictor.learning.predictor as predictor_module
    from pioneer_push_predictor.learning.predictor import PRODUCT_MEMO_LIMIT

    rng = np.random.default_rng(3)
    predictor = PushPredictor.__new__(PushPredictor)
    predictor._products = {}
    predictor._work = predictor_module.WorkArrays()
    built = []

    class Counting(predictor_module.ExpertProduct):
        def __init__(self, experts, frame, work):
            built.append(experts)
            super().__init__(experts, frame, work)

    monkeypatch.setattr(predictor_module, "ExpertProduct", Counting)
    experts = _random_experts(rng, ((5, 0.01, 100.0), (4, 0.02, 50.0)))
    b = make_pose([1.0, 0.2, 0.1], quat_from_yaw(0.4))
    first = predictor._product(experts, b)
    assert predictor._product(list(experts), b.copy()) is first  # the same experts and frame
    assert predictor._product(experts[::-1], b) is not first  # other experts
    assert predictor._product(experts, b + [0.01, 0, 0, 0, 0, 0, 0]) is not first  # other frame
    for _ in range(PRODUCT_MEMO_LIMIT + 3):
        predictor._product(_random_experts(rng, ((3, 0.01, 100.0),)), b)
    assert len(predictor._products) == PRODUCT_MEMO_LIMIT
    assert predictor._product(experts, b) is not first  # dropped, built again
    assert len(built) == 3 + (PRODUCT_MEMO_LIMIT + 3) + 1


def test_compose_one_is_compose_bit_for_bit():
    from pioneer_push_predictor.geometry import random_poses
    from pioneer_push_predictor.learning.predictor import _compose_one

    rng = np.random.default_rng(5)
    for n in (1, 7, 300):
        a, b = random_poses(rng, (), 2.0), random_poses(rng, (n,), 2.0)
        np.testing.assert_array_equal(_compose_one(a, b), compose(a, b))
