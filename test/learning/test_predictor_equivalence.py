"""The fast paths of the predictor give the predictions of the plain computation.

The search scores candidates with :class:`ExpertProduct` and keeps per-shot results in
caches; a prediction must not depend on either. The reference here scores with
:func:`poe_log_likelihood` (each expert's own ``log_density``, summed) and starts from
empty caches: the same seed must give the same poses and motions (the annealing takes the
same steps), log-likelihoods equal to rounding and covariances equal to the rounding the
Hessian's finite differences amplify (steps of 2 mm and 0.01 rad divide it by up to 4e-6).
"""

import numpy as np
import pytest

import pioneer_push_predictor.learning.predictor as predictor_module
from pioneer_push_predictor.geometry import relative
from pioneer_push_predictor.learning import (
    STRAIGHT,
    TURN_LEFT,
    DensityCalibration,
    PredictorBudget,
    PushPredictor,
    context_model,
)
from pioneer_push_predictor.learning.predictor import poe_log_likelihood

BUDGET = PredictorBudget(candidates=20, samples_per_candidate=10, iterations=12, keep=5)
DENSITY = DensityCalibration(scale=1.0, sigma_xy=0.01, sigma_yaw=0.05)


class _PlainProduct:
    """The reference: Σ_e w_e log M_e(m_b) by each expert's own log density (of the world
    poses' motions ``m_b = b⁻¹ ∘ f`` about a ``frame`` ``b``)."""

    def __init__(self, experts, frame=None, work=None):
        self.experts = experts
        self.frame = frame

    def __call__(self, poses):
        poses = np.asarray(poses, dtype=np.float64).reshape(-1, 7)
        m_b = poses if self.frame is None else relative(self.frame, poses)
        return poe_log_likelihood(self.experts, m_b)


def _assert_same(got, want):
    np.testing.assert_array_equal(got.link_pose, want.link_pose)
    np.testing.assert_array_equal(got.environment_frames, want.environment_frames)
    np.testing.assert_allclose(got.motions, want.motions, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(got.object_poses, want.object_poses, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(got.log_likelihoods, want.log_likelihoods, rtol=1e-12, atol=1e-9)
    if want.covariances is None:
        assert got.covariances is None
    else:
        scale = np.abs(want.covariances).max(axis=(1, 2), keepdims=True)
        np.testing.assert_allclose(got.covariances / scale, want.covariances / scale,
                                   rtol=0.0, atol=1e-6)  # fmt: skip


@pytest.mark.parametrize(("search", "k", "improved"),
                         [("se2", 0, True), ("se2", 3, True), ("se3", 3, True),
                          ("se2", 3, False)])  # fmt: skip
def test_fast_search_and_caches_give_the_plain_prediction(synthetic, monkeypatch, search, k,
                                                           improved):  # fmt: skip
    model, _, cube, _ = synthetic
    if improved:
        model = context_model(model)
    density = DENSITY if improved else None
    action = TURN_LEFT if improved else STRAIGHT

    def predict(predictor, seed):
        return predictor.predict(cube, action, link="front", num_env_contacts=k, rng=seed)

    fast = PushPredictor(model, BUDGET, search=search, density=density)
    warm = [predict(fast, seed) for seed in (3, 4, 3)]  # the third on warm caches
    monkeypatch.setattr(predictor_module, "ExpertProduct", _PlainProduct)
    for seed, got in zip((3, 4, 3), warm, strict=True):
        plain = PushPredictor(model, BUDGET, search=search, density=density)
        _assert_same(got, predict(plain, seed))
