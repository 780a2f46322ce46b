"""Kernels on positions, curvature descriptors and unit quaternions (paper §III-C).

All log densities are natural logarithms with respect to Lebesgue measure on ``R^d`` and the
surface measure on the unit sphere ``S³`` (total area ``2π²``) for quaternions
``[qx, qy, qz, qw]``. Evaluation is in log space; nothing underflows to zero.

- :func:`log_gaussian`: isotropic or diagonal Gaussian, ``σ`` per dimension (metres for
  positions, descriptor units for curvatures).
- :func:`log_antipodal_vmf`: ``Θ(q | μ, κ) = C₄(κ) · ½ [exp(κ μᵀq) + exp(−κ μᵀq)]`` with
  ``C₄(κ) = κ / (4π² I₁(κ))``; symmetric in ``q ↔ −q``. Its angular spread is about
  ``2/√κ`` rad per axis (κ = 200 ≈ 8°).
- :func:`sample_antipodal_vmf`: Wood's (1994) rejection sampler on ``S³``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import ive

from pioneer_push_predictor.density.errors import DensityError
from pioneer_push_predictor.geometry import quat_multiply
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.rng import RngLike, as_generator

LOG_2PI = float(np.log(2.0 * np.pi))
LOG_2 = float(np.log(2.0))
#: log of the area 2π² of the unit sphere S³: the uniform density there is −LOG_S3_AREA.
LOG_S3_AREA = float(np.log(2.0 * np.pi**2))
#: Below this concentration the vMF normaliser uses its κ → 0 limit 1/(2π²).
KAPPA_EPS = 1e-8
#: Wood's sampler gives up after this many rounds (acceptance is > 60 % for every κ).
MAX_REJECTION_ROUNDS = 200


def _check_positive(value: ArrayLike, what: str) -> FloatArray:
    arr = np.asarray(value, dtype=np.float64)
    if np.any(~np.isfinite(arr)) or np.any(arr <= 0.0):
        msg = f"{what} must be finite and > 0, got {value!r}"
        raise DensityError(msg)
    return arr


def log_gaussian(x: ArrayLike, mean: ArrayLike, sigma: ArrayLike) -> FloatArray:
    """Log density of ``N(x | mean, diag(σ²))``; ``x``, ``mean`` ``(..., d)`` broadcast.

    ``sigma`` is a scalar (isotropic) or ``(d,)``.
    """
    x = np.asarray(x, dtype=np.float64)
    sigma = _check_positive(sigma, "Gaussian bandwidth")
    d = x.shape[-1]
    sigma = np.broadcast_to(sigma, (d,))
    z = (x - np.asarray(mean, dtype=np.float64)) / sigma
    out: FloatArray = -0.5 * np.sum(z * z, axis=-1) - np.sum(np.log(sigma)) - 0.5 * d * LOG_2PI
    return out


def gaussian_log_normalizer(sigma: ArrayLike, dim: int) -> float:
    """``−Σ log σ_j − d/2 log 2π`` of a ``dim``-variate diagonal Gaussian."""
    sigma = np.broadcast_to(_check_positive(sigma, "Gaussian bandwidth"), (dim,))
    return float(-np.sum(np.log(sigma)) - 0.5 * dim * LOG_2PI)


def log_vmf_normalizer(kappa: float) -> float:
    """``log C₄(κ) = log κ − log 4π² − log I₁(κ)``, stable for every ``κ ≥ 0``.

    Uses the exponentially scaled Bessel function, ``log I₁(κ) = log ive(1, κ) + κ``.
    """
    kappa = float(kappa)
    if not np.isfinite(kappa) or kappa < 0.0:
        msg = f"vMF concentration must be finite and >= 0, got {kappa!r}"
        raise DensityError(msg)
    if kappa < KAPPA_EPS:
        return -LOG_S3_AREA
    return float(np.log(kappa) - np.log(4.0 * np.pi**2) - (np.log(ive(1, kappa)) + kappa))


def log_antipodal_vmf_from_dot(dot: ArrayLike, kappa: float) -> FloatArray:
    """``log Θ`` given the inner products ``μᵀq`` (any shape); exact and stable.

    ``log ½[e^{κt} + e^{−κt}] = κ|t| + log1p(e^{−2κ|t|}) − log 2``.
    """
    t = np.abs(np.asarray(dot, dtype=np.float64))
    kt = kappa * t
    return log_vmf_normalizer(kappa) + kt + np.log1p(np.exp(-2.0 * kt)) - LOG_2


def log_antipodal_vmf(q: ArrayLike, mu: ArrayLike, kappa: float) -> FloatArray:
    """``log Θ(q | μ, κ)`` for unit quaternions ``q``, ``μ`` ``(..., 4)`` (broadcast)."""
    dot = np.sum(np.asarray(q, dtype=np.float64) * np.asarray(mu, dtype=np.float64), axis=-1)
    return log_antipodal_vmf_from_dot(dot, kappa)


def kappa_from_angle(angle: float) -> float:
    """Concentration whose per-axis angular spread ``2/√κ`` is ``angle`` (rad)."""
    angle = float(_check_positive(angle, "angular spread"))
    return 4.0 / angle**2


def angle_from_kappa(kappa: float) -> float:
    """Per-axis angular spread ``2/√κ`` (rad) of concentration ``κ``."""
    return 2.0 / float(np.sqrt(_check_positive(kappa, "vMF concentration")))


def _wood_w(kappa: float, n: int, gen: np.random.Generator) -> FloatArray:
    """``n`` draws of ``w = μᵀq`` of a vMF on ``S³`` (dimension m = 4), Wood (1994)."""
    m1 = 3.0
    b = m1 / (2.0 * kappa + np.sqrt(4.0 * kappa**2 + m1**2))  # = (−2κ + √(4κ²+9))/3, stable
    x0 = (1.0 - b) / (1.0 + b)
    c = kappa * x0 + m1 * np.log(1.0 - x0 * x0)
    out = np.empty(n)
    todo = np.arange(n)
    for _ in range(MAX_REJECTION_ROUNDS):
        if todo.size == 0:
            return out
        z = gen.beta(m1 / 2.0, m1 / 2.0, size=todo.size)
        w = (1.0 - (1.0 + b) * z) / (1.0 - (1.0 - b) * z)
        u = gen.uniform(size=todo.size)
        ok = kappa * w + m1 * np.log(1.0 - x0 * w) - c >= np.log(u)
        out[todo[ok]] = w[ok]
        todo = todo[~ok]
    msg = "vMF rejection sampler did not converge"  # pragma: no cover - acceptance > 60 %
    raise DensityError(msg)


def sample_vmf_about_identity(kappa: float, n: int, rng: RngLike = None) -> FloatArray:
    """``(n, 4)`` unit quaternions from a vMF centred on the identity ``[0, 0, 0, 1]``."""
    gen = as_generator(rng)
    kappa = float(kappa)
    if kappa < KAPPA_EPS:
        q = gen.normal(size=(n, 4))
        uniform: FloatArray = q / np.linalg.norm(q, axis=-1, keepdims=True)
        return uniform
    w = _wood_w(kappa, n, gen)
    v = gen.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    return np.concatenate([np.sqrt(np.maximum(1.0 - w * w, 0.0))[:, None] * v, w[:, None]], -1)


def sample_antipodal_vmf(mean: ArrayLike, kappa: float, rng: RngLike = None) -> FloatArray:
    """One sample per mean quaternion ``(..., 4)``: ``mean ⊗ δ`` with ``δ`` a vMF about identity.

    Each sample's sign is random, so that samples cover both modes ``±μ`` of ``Θ``.
    """
    gen = as_generator(rng)
    mean = np.asarray(mean, dtype=np.float64)
    flat = mean.reshape(-1, 4)
    delta = sample_vmf_about_identity(kappa, len(flat), gen)
    sign = np.where(gen.uniform(size=(len(flat), 1)) < 0.5, -1.0, 1.0)
    return (sign * quat_multiply(flat, delta)).reshape(mean.shape)


def scott_bandwidth(values: ArrayLike, factor: float = 1.0, min_sigma: float = 1e-6) -> FloatArray:
    """Per-dimension Gaussian bandwidths by Scott's rule, ``σ_j = s · n^(−1/(d+4)) · std_j``.

    ``values`` ``(n, d)``; ``min_sigma`` keeps a constant dimension from giving σ = 0.
    """
    values = np.asarray(values, dtype=np.float64)
    if values.ndim != 2 or len(values) < 2:
        msg = f"Scott's rule needs (n >= 2, d) values, got shape {values.shape}"
        raise DensityError(msg)
    n, d = values.shape
    sigma = float(factor) * n ** (-1.0 / (d + 4)) * values.std(axis=0, ddof=1)
    out: FloatArray = np.maximum(sigma, min_sigma)
    return out
