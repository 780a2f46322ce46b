"""Scores of a predictive density over the object's final planar pose ``(x, y, yaw)``.

A prediction's density is a Gaussian mixture (:class:`PlanarMixture`): one component per
kept prediction, weighted by the softmax of the log-likelihoods, each with the
prediction's covariance over ``(x, y, yaw)`` (m, m, rad) — and, where the predictor's
density has a tail, a second, wider component per prediction with a share of its weight.
Yaw lives on the circle: a component is evaluated at the nearest turn of the yaw (a
wrapped normal with ``σ_yaw`` well below π), and samples are wrapped to [−π, π).

The scores (lower is better for the last two):

- ``cover50`` / ``cover90``: is the truth inside the density's 50 % / 90 % highest-density
  region? The region's level is the (1 − α) quantile of the log density at samples drawn
  from the mixture; the truth is inside when its log density is at or above it. A
  calibrated density has the truth inside 50 % / 90 % of the time.
- ``nll``: −log p(truth) (density per m² per rad).
- ``energy``: the energy score E‖X − y‖ − ½ E‖X − X′‖ (Gneiting & Raftery 2007) over
  ``(x, y, ρ · yaw)`` with ρ = :data:`YAW_LENGTH` m, so a yaw error counts like the motion
  of a point ρ from the centre; a proper score that rewards both sharpness and
  calibration, in metres.

Predictions without covariances (the paper-faithful predictors, baseline, oracle) are
scored as point predictions with :data:`POINT_SIGMA` — their coverage then says how often
the truth is within a few millimetres of a prediction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pioneer_push_predictor.geometry import wrap_angle
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.rng import RngLike, as_generator

#: Length (m) that turns yaw (rad) into a distance for the energy score.
YAW_LENGTH = 0.1
#: σ of a point prediction: 5 mm in x and y, 0.5° in yaw.
POINT_SIGMA = (0.005, 0.005, float(np.deg2rad(0.5)))
#: Samples drawn to find highest-density levels and the energy score.
SCORE_SAMPLES = 2000


@dataclass(frozen=True)
class PlanarMixture:
    """Gaussian mixture over ``(x, y, yaw)``: ``weights`` ``(K,)`` (sum 1), ``means``
    ``(K, 3)``, ``covariances`` ``(K, 3, 3)``."""

    weights: FloatArray
    means: FloatArray
    covariances: FloatArray

    def __post_init__(self) -> None:
        k = len(self.weights)
        if self.means.shape != (k, 3) or self.covariances.shape != (k, 3, 3) or k == 0:
            msg = "a planar mixture needs K >= 1 weights, (K, 3) means, (K, 3, 3) covariances"
            raise ValueError(msg)

    @classmethod
    def from_predictions(
        cls,
        poses_xyyaw: ArrayLike,
        log_likelihoods: ArrayLike,
        covariances: ArrayLike | None = None,
        tail: tuple[float, float] = (0.0, 1.0),
    ) -> PlanarMixture:
        """The density of predictions ``(K, 3)`` with their log-likelihoods ``(K,)`` and
        covariances ``(K, 3, 3)`` (None: point predictions, :data:`POINT_SIGMA`).
        ``tail`` ``(weight, scale)``: a share ``weight`` of each prediction's mass has
        ``scale`` × its covariance (``weight`` 0: none)."""
        means = np.asarray(poses_xyyaw, dtype=np.float64).reshape(-1, 3)
        ll = np.asarray(log_likelihoods, dtype=np.float64).reshape(-1)
        if not np.isfinite(ll).all():
            ll = np.zeros(len(means))
        w = np.exp(ll - ll.max())
        w /= w.sum()
        if covariances is None:
            cov = np.broadcast_to(np.diag(np.square(POINT_SIGMA)), (len(means), 3, 3)).copy()
        else:
            cov = np.asarray(covariances, dtype=np.float64).reshape(-1, 3, 3)
        weight, scale = float(tail[0]), float(tail[1])
        if not (0.0 <= weight < 1.0 and scale > 0.0):
            msg = f"a density tail needs 0 <= weight < 1 and scale > 0, got {tail}"
            raise ValueError(msg)
        if weight > 0.0:
            w = np.concatenate([(1.0 - weight) * w, weight * w])
            means = np.concatenate([means, means])
            cov = np.concatenate([cov, scale * cov])
        return cls(w, means, cov)

    def _chol(self) -> tuple[NDArray[np.floating[Any]], FloatArray]:
        sym = 0.5 * (self.covariances + np.swapaxes(self.covariances, -1, -2))
        chol = np.linalg.cholesky(sym + 1e-12 * np.eye(3))
        logdet = 2.0 * np.log(np.diagonal(chol, axis1=-2, axis2=-1)).sum(-1)
        return chol, logdet

    def log_pdf(self, x: ArrayLike) -> FloatArray:
        """``(N,)`` log density at poses ``(N, 3)`` (or ``(3,)``)."""
        x = np.asarray(x, dtype=np.float64).reshape(-1, 3)
        chol, logdet = self._chol()
        d = x[:, None, :] - self.means[None]  # (N, K, 3)
        d[..., 2] = wrap_angle(d[..., 2])
        z = np.linalg.solve(chol[None], d[..., None])[..., 0]
        log_k = -0.5 * np.sum(z * z, -1) - 0.5 * logdet[None] - 1.5 * np.log(2.0 * np.pi)
        log_k += np.log(np.maximum(self.weights, 1e-300))[None]
        m = log_k.max(axis=1, keepdims=True)
        return (m + np.log(np.exp(log_k - m).sum(axis=1, keepdims=True)))[:, 0]

    def sample(self, n: int, rng: RngLike = None) -> FloatArray:
        """``(n, 3)`` draws, yaw wrapped to [−π, π)."""
        gen = as_generator(rng)
        chol, _ = self._chol()
        k = gen.choice(len(self.weights), size=n, p=self.weights)
        x = self.means[k] + np.einsum("nij,nj->ni", chol[k], gen.normal(size=(n, 3)))
        x[:, 2] = wrap_angle(x[:, 2])
        return x


@dataclass(frozen=True)
class DensityScores:
    """Scores of one density against one truth (module docstring)."""

    cover50: bool
    cover90: bool
    nll: float
    energy: float


def _energy(samples: FloatArray, truth: FloatArray) -> float:
    scale = np.array([1.0, 1.0, YAW_LENGTH])

    def dist(a, b):
        d = a - b
        d[..., 2] = wrap_angle(d[..., 2])
        return np.linalg.norm(d * scale, axis=-1)

    half = len(samples) // 2
    spread = dist(samples[:half], samples[half : 2 * half]).mean()
    return float(dist(samples, truth[None]).mean() - 0.5 * spread)


def score_density(
    density: PlanarMixture, truth: ArrayLike, rng: RngLike = 0, samples: int = SCORE_SAMPLES
) -> DensityScores:
    """Coverage of the 50 % / 90 % regions, NLL and energy score of ``truth`` ``(3,)``."""
    t = np.asarray(truth, dtype=np.float64).reshape(3)
    x = density.sample(samples, rng)
    log_p = density.log_pdf(x)
    log_t = float(density.log_pdf(t)[0])
    return DensityScores(
        cover50=bool(log_t >= np.quantile(log_p, 0.5)),
        cover90=bool(log_t >= np.quantile(log_p, 0.1)),
        nll=-log_t,
        energy=_energy(x, t),
    )
