"""The ``hybrid`` predictor: the physics ensemble as proposals, the learned experts as
judges.

The physics predictor (:mod:`~pioneer_push_predictor.predictors.physics`) says what the
reconstructed shape does under plausible physics; the learned product of experts says
what pushes of familiar contacts did in training. The hybrid multiplies the two densities
— the physics ensemble's kernel density is one more expert in the product — and evaluates
the product where the physics ensemble put its members:

    log p(m) = log K_physics(m) + β Σ_e log M_e(m)

with ``M_e`` the learned experts of the push — those the improved RO+kOE (``ro3oe``)
multiplies: on the model set it chooses for the push (the flat cube set, or the curved
set where the touched surface looks curved, with that set's object–environment experts),
the robot–object expert and ``num_env_contacts`` object–environment experts, each raised
to its familiarity weight as in the learned product —, each clipped below at
``floor_log_density`` (an expert that has never seen a motion like a physics outcome
lowers its weight but cannot veto it), tempered by ``β`` (:attr:`HybridSettings.beta`:
the experts were trained in one world, the physics knows nothing of the training).

Variants (:class:`HybridVariant`):

- ``reweight``: the members keep their poses; importance weights ``∝ exp(β Σ_e log M_e)``
  re-weight the ensemble's density; the likeliest members under the product are kept;
- ``refine``: as ``reweight``, then every kept member moves by a few steps of simulated
  annealing on ``log p`` in the plane (the learned experts pull it to where training
  pushes of this contact ended), the kernel density of the physics acting as a prior that
  keeps it near the simulated outcomes.

The experts are used through ``log_density`` only, so the hybrid follows whatever the
learned models become.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from pioneer_push_predictor.geometry import relative
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.learning import MotionExpert, PushModel, PushPrediction
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.metrics import PlanarMixture
from pioneer_push_predictor.predictors.base import (
    Family,
    GroundTruth,
    Needs,
    PredictorResources,
    PredictorSpec,
    PushQuery,
    register,
)
from pioneer_push_predictor.predictors.learned import improved, improved_predictors
from pioneer_push_predictor.predictors.physics import (
    PhysicsPredictor,
    PhysicsSettings,
    kernel_density,
    physics_settings,
    poses_at_planar,
    prediction_from_planar,
)


class HybridVariant(Enum):
    REWEIGHT = "reweight"
    REFINE = "refine"


#: The temper of the learned experts: the β with the lowest best-prediction d_norm over
#: the validation pushes of both worlds (``scripts/physics_calibration.py --contacts 1
#: --shots 2``, results/physics_calibration/shots2_hybrid: mean of the two worlds' means
#: 0.0234 at β 0.01 against 0.0245 at β 0 and 0.0257 at the earlier 0.3).
BETA = 0.01
#: How far the kept predictions move from the members towards the product's mean
#: (:func:`~pioneer_push_predictor.predictors.physics.centred_density`; 0: the members
#: themselves). Chosen on validation pushes (``scripts/physics_calibration.py``,
#: ``hybrid_centring`` in results/physics_calibration/summary.json).
CENTRING = 0.75


@dataclass(frozen=True)
class HybridSettings:
    """``beta``: temper of the learned experts; ``num_env_contacts``: object–environment
    experts besides the robot–object one; ``floor_log_density``: clip of each expert's
    log density; ``refine_steps`` and ``refine_step`` ``(m, rad)``: the annealing of
    ``refine`` (step sizes shrink linearly to a tenth); ``centring``: the share of the
    way from each kept member to the product's mean its prediction is moved
    (:data:`CENTRING`); ``physics``: the proposals."""

    variant: HybridVariant = HybridVariant.REWEIGHT
    beta: float = BETA
    centring: float = CENTRING
    num_env_contacts: int = 3
    floor_log_density: float = -30.0
    refine_steps: int = 20
    refine_step: tuple[float, float] = (0.004, float(np.deg2rad(1.5)))
    physics: PhysicsSettings = field(default_factory=PhysicsSettings)


def weighted_kernel_density(
    planar: FloatArray, weights: FloatArray, floor: tuple[float, float, float]
) -> PlanarMixture:
    """Gaussian kernels on ``planar`` ``(N, 3)`` with ``weights`` ``(N,)``: Scott's
    bandwidth of the weighted covariance (effective sample size) plus ``floor`` ²."""
    w = np.asarray(weights, dtype=np.float64)
    w = w / w.sum()
    mean = w @ planar
    d = planar - mean
    cov = np.einsum("k,ki,kj->ij", w, d, d)
    n_eff = 1.0 / float(np.sum(w * w))
    bandwidth = n_eff ** (-2.0 / 7.0) * cov + np.diag(np.square(floor))
    n = len(planar)
    return PlanarMixture(w, planar.copy(), np.broadcast_to(bandwidth, (n, 3, 3)).copy())


def hybrid_density(
    planar: FloatArray, learned: FloatArray, floor: tuple[float, float, float], beta: float
) -> tuple[PlanarMixture, PlanarMixture]:
    """``(density, prior)`` of an ensemble's members ``planar`` ``(N, 3)`` judged by the
    learned experts' summed log densities ``learned`` ``(N,)``: ``prior`` the physics'
    kernel density, ``density`` the same kernels weighted ``∝ exp(beta · learned)``."""
    prior = kernel_density(planar, floor)
    logw = beta * np.asarray(learned, dtype=np.float64)
    # The experts re-rank the members (the kept ones, and their softmax weights, come
    # from the weighted density); the spread stays the physics ensemble's: the experts
    # know the training world, not this push's hidden physics (on validation pushes a
    # density narrowed by the weights covered the truth far less often).
    return weighted_kernel_density(planar, np.exp(logw - logw.max()), floor), prior


class HybridPredictor:
    """See the module docstring."""

    def __init__(self, model: PushModel, resources: PredictorResources, settings: HybridSettings):
        """``model``: a trained model as loaded (the improved predictors' bandwidths and
        model-set choice are applied here)."""
        self.settings = settings
        self.learned = improved(
            improved_predictors(model, resources.budget), settings.num_env_contacts, check=False
        )
        self.physics = PhysicsPredictor(settings.physics)

    def push_experts(self, query: PushQuery, rng: np.random.Generator) -> list[MotionExpert]:
        """The learned experts that judge ``query``'s members (none where the learned
        model cannot place the contact)."""
        try:
            return self.learned.push_experts(query, rng)
        except LearningError:
            return []

    def expert_log_density(
        self, experts: list[MotionExpert], start: FloatArray, finals: FloatArray
    ) -> FloatArray:
        """``Σ_e w_e max(log M_e, floor)`` at world poses ``finals`` ``(N, 7)`` of the
        tracked frame that started at ``start``."""
        s = self.settings
        m_b = relative(start, finals)
        total = np.zeros(len(finals))
        for expert in experts:
            # An object–environment expert of an unfamiliar contact votes with its
            # familiarity weight, as in the learned product (MotionExpert.weight).
            total += expert.weight * np.maximum(expert.log_density(m_b), s.floor_log_density)
        return total

    def predict(
        self, query: PushQuery, rng: np.random.Generator, truth: GroundTruth | None = None
    ) -> PushPrediction:
        del truth
        t0 = time.perf_counter()
        s = self.settings
        ens = self.physics.simulate(query, rng)
        experts = self.push_experts(query, rng)
        floor = s.physics.floor_for(ens.reconstruction.completion)
        learned = (
            self.expert_log_density(experts, ens.start, ens.finals)
            if experts
            else np.zeros(len(ens.finals))
        )
        density, prior = hybrid_density(ens.planar, learned, floor, s.beta)
        finals = ens.finals
        keep = query.num_predictions or s.physics.keep
        notes = {
            "completion": ens.reconstruction.completion.value,
            "variant": s.variant.value,
            "experts": str(len(experts)),
        }
        if s.variant is HybridVariant.REFINE and experts:
            finals, planar = self._refine(experts, prior, ens.start, ens.finals, ens.planar, rng)
            density = weighted_kernel_density(planar, density.weights, floor)
        return prediction_from_planar(
            query, ens.start, finals, density, keep, t0, notes, spread=prior,
            tail=self.physics.settings.tail, centring=s.centring,
        )  # fmt: skip

    def _refine(self, experts, prior: PlanarMixture, start, finals, planar, rng):
        """A few annealing steps per member on log K_physics + β Σ log M_e (planar)."""
        s = self.settings

        def score(xy_yaw: FloatArray) -> FloatArray:
            poses = poses_at_planar(start, xy_yaw)
            return prior.log_pdf(xy_yaw) + s.beta * self.expert_log_density(experts, start, poses)

        state = planar.copy()
        value = score(state)
        for t in np.linspace(1.0, 0.1, s.refine_steps):
            prop = state.copy()
            prop[:, :2] += rng.normal(size=(len(state), 2)) * s.refine_step[0] * t
            prop[:, 2] += rng.normal(size=len(state)) * s.refine_step[1] * t
            new = score(prop)
            accept = new >= value
            state[accept] = prop[accept]
            value[accept] = new[accept]
        return poses_at_planar(start, state), state


def _hybrid(**overrides):
    def factory(resources: PredictorResources) -> HybridPredictor:
        assert resources.model is not None
        physics = physics_settings(resources)
        return HybridPredictor(
            resources.model, resources, HybridSettings(physics=physics, **overrides)
        )

    return factory


_MODEL = frozenset({Needs.MODEL})
HYBRID = register(
    PredictorSpec(
        "hybrid", "Hybrid", Family.HYBRID, _hybrid(), _MODEL,
        "the physics ensemble re-weighted by the learned RO+3OE experts", rank=45,
    )
)  # fmt: skip
HYBRID_MEMBERS = register(
    PredictorSpec(
        "hybrid_members", "Hybrid (members)", Family.HYBRID, _hybrid(centring=0.0), _MODEL,
        "the hybrid keeping the re-weighted ensemble's members themselves (not moved "
        "towards the product's mean)", rank=47,
    )
)  # fmt: skip
HYBRID_REFINE = register(
    PredictorSpec(
        "hybrid_refine", "Hybrid (refine)", Family.HYBRID,
        _hybrid(variant=HybridVariant.REFINE), _MODEL,
        "the physics ensemble re-weighted by the learned experts, then refined on their "
        "product", rank=46,
    )
)  # fmt: skip

__all__ = [
    "CENTRING",
    "HYBRID",
    "HYBRID_MEMBERS",
    "HYBRID_REFINE",
    "HybridPredictor",
    "HybridSettings",
    "HybridVariant",
    "hybrid_density",
    "weighted_kernel_density",
]
