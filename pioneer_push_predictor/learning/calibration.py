"""A predictive density for the product of experts: Laplace covariances at the kept
predictions, calibrated on the validation set.

Around each kept prediction (a mode the search found) the log-likelihood of the product
of experts is approximated by a quadratic in the final ``(x, y, yaw)``: its Hessian ``H``
by central differences (steps :data:`STEP_XY`, :data:`STEP_YAW`), the Laplace covariance
``−H⁻¹`` (eigenvalues clipped so every σ stays within :data:`MIN_SIGMA` … :data:`MAX_SIGMA`).
That covariance only knows the kernels' widths and how the experts agree; the model's own
error (a contact unlike the training contacts, the learned motions' bias) is not in it. So
the covariance a prediction carries is

    Σ = scale · (−H⁻¹) + diag(σ_xy², σ_xy², σ_yaw²),

with :class:`DensityCalibration` ``(scale, sigma_xy, sigma_yaw)`` fitted on the validation
set by minimising the negative log density of the true outcomes
(:func:`pioneer_push_predictor.training.calibrate.fit_calibration`) and stored in the
model file.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pioneer_push_predictor.geometry.se3 import FloatArray

#: Finite-difference steps of the Hessian: 2 mm and 0.01 rad.
STEP_XY = 0.002
STEP_YAW = 0.01
#: Bounds of the Laplace σ per axis (m, m, rad).
MIN_SIGMA = np.array([1e-4, 1e-4, 1e-4])
MAX_SIGMA = np.array([0.3, 0.3, np.pi])


@dataclass(frozen=True)
class DensityCalibration:
    """``Σ = scale · Σ_laplace + diag(sigma_xy², sigma_xy², sigma_yaw²)`` (m, rad)."""

    scale: float = 1.0
    sigma_xy: float = 0.0
    sigma_yaw: float = 0.0

    def __post_init__(self) -> None:
        if not (self.scale >= 0.0 and self.sigma_xy >= 0.0 and self.sigma_yaw >= 0.0):
            msg = f"density calibration needs non-negative values, got {self}"
            raise ValueError(msg)

    def apply(self, laplace: FloatArray) -> FloatArray:
        """``(K, 3, 3)`` calibrated covariances of Laplace covariances ``(K, 3, 3)``."""
        floor = np.diag([self.sigma_xy**2, self.sigma_xy**2, self.sigma_yaw**2])
        return self.scale * laplace + floor


def laplace_covariances(
    log_likelihood: Callable[[FloatArray], FloatArray], modes: FloatArray
) -> FloatArray:
    """``(K, 3, 3)`` Laplace covariances of ``log_likelihood`` (``(N, 3)`` → ``(N,)``) at
    ``modes`` ``(K, 3)`` ``(x, y, yaw)``."""
    modes = np.asarray(modes, dtype=np.float64).reshape(-1, 3)
    step = np.array([STEP_XY, STEP_XY, STEP_YAW])
    offsets = [np.zeros(3)]
    for i in range(3):
        for s in (1.0, -1.0):
            e = np.zeros(3)
            e[i] = s * step[i]
            offsets.append(e)
    pairs = [(0, 1), (0, 2), (1, 2)]
    for i, j in pairs:
        for si, sj in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            e = np.zeros(3)
            e[i], e[j] = si * step[i], sj * step[j]
            offsets.append(e)
    off = np.array(offsets)  # (19, 3)
    points = modes[:, None, :] + off[None]
    f = log_likelihood(points.reshape(-1, 3)).reshape(len(modes), len(off))
    h = np.zeros((len(modes), 3, 3))
    f0 = f[:, 0]
    for i in range(3):
        h[:, i, i] = (f[:, 1 + 2 * i] - 2.0 * f0 + f[:, 2 + 2 * i]) / step[i] ** 2
    for n, (i, j) in enumerate(pairs):
        b = 7 + 4 * n
        h[:, i, j] = h[:, j, i] = (f[:, b] - f[:, b + 1] - f[:, b + 2] + f[:, b + 3]) / (
            4.0 * step[i] * step[j]
        )
    # Σ = (−H)⁻¹ with the curvature of each eigen-direction clipped into the σ bounds.
    vals, vecs = np.linalg.eigh(-h)
    lo = 1.0 / MAX_SIGMA.max() ** 2
    hi = 1.0 / MIN_SIGMA.min() ** 2
    vals = np.clip(np.nan_to_num(vals, nan=lo), lo, hi)
    cov = np.einsum("kij,kj,klj->kil", vecs, 1.0 / vals, vecs)
    sigma = np.sqrt(np.clip(np.diagonal(cov, axis1=1, axis2=2), 0.0, None))
    scale = np.clip(sigma, MIN_SIGMA, MAX_SIGMA) / np.maximum(sigma, 1e-300)
    out: FloatArray = cov * scale[:, :, None] * scale[:, None, :]
    return out
