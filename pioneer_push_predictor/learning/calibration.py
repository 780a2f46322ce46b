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

One scale for every push is too wide where the models know the contact and too narrow
where they do not (the errors on an unfamiliar shape are several times those on the
training shape). So the whole covariance also grows with the robot–object contact's
familiarity deficit ``d`` (nats below the least familiar tenth of the training contacts,
0 for a familiar contact; ``MotionModel.familiarity_deficit``):

    Σ(d) = (1 + familiarity_gain · log(1 + d)) · Σ,

the logarithm because a kernel density's deficit grows with the square of the distance
to the training contacts while the motion error grows with the distance. ``familiarity_gain``
is fitted with the rest (0: one scale for all, the behaviour of models calibrated before).

The errors are heavy-tailed: most pushes are predicted within the kernels' width, a few
(a contact that looks familiar but is not, a push that turns the other way) are off by
several times that. One Gaussian fitted to both is too wide for the many and still too
narrow for the few (on validation pushes: truths inside the 50 % region 75–82 % of the
time, inside the 90 % region 89 %). So each prediction's density is a scale mixture of a
core and a tail with the same shape,

    (1 − tail_weight) · N(μ, Σ(d)) + tail_weight · N(μ, tail_scale · Σ(d)),

``tail_weight`` and ``tail_scale`` (a variance factor) fitted with the rest (weight 0: one
Gaussian, the behaviour of models calibrated before). Its covariance, for consumers that
want one matrix (the ``predict_push`` service), is
``(1 − tail_weight + tail_weight · tail_scale) · Σ(d)`` (:meth:`DensityCalibration.spread`).

All of that is fitted on pushes of the trained actions. At an action no discrete model was
trained on, an action-conditioned model answers (:mod:`~pioneer_push_predictor.learning.actions`),
and its errors grow with the commanded travel ``v · T`` faster than its Laplace covariance
does (the kernels' widths do not grow with the push): with the calibration above, the truth
lay inside the 90 % region of 93–96 % of the short validation pushes (under 0.2 m) but of
22–26 % of those over 0.8 m. So there the whole density (core and tail) is widened by

    k(a) = untrained_action_factor · (v T / REFERENCE_TRAVEL) ^ untrained_travel_exponent,

both fitted on validation pushes over the action range, with the rest of the calibration
held fixed (:func:`pioneer_push_predictor.training.calibrate.fit_action_scaling`; factor 1
and exponent 0: no widening, the behaviour of models calibrated before).

Neither the Laplace covariance nor the contact's familiarity knows when a shape is new
while its contacts look familiar (a hexagon's faces are flat like the cube's; it turns
over its corners sooner). What does know is an independent check of the prediction: one
simulation of the shot's reconstructed shape under the nominal physics
(:class:`~pioneer_push_predictor.predictors.physics.NominalCheck`). Where the learned
best prediction and that check disagree by ``c`` (m: the planar distance, with 2.9° of
yaw counted as ``CHECK_LENGTH``), the whole density is widened by

    g(c) = 1 + check_gain · (c / CHECK_LENGTH)²,

``check_gain`` fitted with the rest; a push whose check could not run is widened as if
``c`` were ``check_missing`` (the validation pushes' 90th percentile of ``c``). On
validation pushes the learned error and ``c`` correlate at 0.95 (the check itself errs a
third as much as the learned models there); check gain 0: no widening, the behaviour of
models calibrated before.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from pioneer_push_predictor.geometry.se3 import FloatArray

#: The travel (m) at which the untrained-action widening is ``untrained_action_factor``:
#: the paper's pushes, 0.1 m/s for 4 s.
REFERENCE_TRAVEL = 0.4
#: Shortest travel (m) the widening is computed for (a shorter push is widened as this).
MIN_TRAVEL = 0.01
#: The disagreement with the check (m) at which the check's widening is ``1 + check_gain``.
CHECK_LENGTH = 0.01

#: Finite-difference steps of the Hessian: 2 mm and 0.01 rad.
STEP_XY = 0.002
STEP_YAW = 0.01
#: Bounds of the Laplace σ per axis (m, m, rad).
MIN_SIGMA = np.array([1e-4, 1e-4, 1e-4])
MAX_SIGMA = np.array([0.3, 0.3, np.pi])


def tail_spread(tail: tuple[float, float]) -> float:
    """The factor from a prediction's core covariance to the covariance of core and tail
    together, ``1 − weight + weight · scale`` for ``tail`` ``(weight, scale)``."""
    weight, scale = float(tail[0]), float(tail[1])
    return 1.0 - weight + weight * scale


@dataclass(frozen=True)
class DensityCalibration:
    """``Σ = (1 + familiarity_gain · log(1 + d)) · (scale · Σ_laplace + diag(sigma_xy²,
    sigma_xy², sigma_yaw²))`` (m, rad; ``d`` the contact's familiarity deficit, nats), the
    core of a prediction's density; a share ``tail_weight`` of it has ``tail_scale`` × that
    covariance; at an untrained action all of it is ``k(a)`` times wider, and ``g(c)``
    times wider where the check disagrees by ``c`` (module docstring)."""

    scale: float = 1.0
    sigma_xy: float = 0.0
    sigma_yaw: float = 0.0
    familiarity_gain: float = 0.0
    tail_weight: float = 0.0
    tail_scale: float = 1.0
    untrained_action_factor: float = 1.0
    untrained_travel_exponent: float = 0.0
    check_gain: float = 0.0
    check_missing: float = 0.0

    def __post_init__(self) -> None:
        values = (self.scale, self.sigma_xy, self.sigma_yaw, self.familiarity_gain,
                  self.check_gain, self.check_missing)  # fmt: skip
        if not all(v >= 0.0 for v in values):
            msg = f"density calibration needs non-negative values, got {self}"
            raise ValueError(msg)
        factor, exponent = self.untrained_action_factor, self.untrained_travel_exponent
        if not (factor > 0.0 and np.isfinite(factor) and np.isfinite(exponent)):
            msg = f"density calibration needs a finite untrained-action factor > 0, got {self}"
            raise ValueError(msg)
        if not (0.0 <= self.tail_weight < 1.0 and self.tail_scale >= 1.0):
            msg = f"density calibration needs 0 <= tail_weight < 1 and tail_scale >= 1, got {self}"
            raise ValueError(msg)

    @property
    def tail(self) -> tuple[float, float]:
        """``(tail_weight, tail_scale)``: the share of each prediction's density that is
        ``tail_scale`` times wider (in variance)."""
        return (float(self.tail_weight), float(self.tail_scale))

    def spread(self) -> float:
        """The factor from the core covariance to the covariance of core and tail
        together: ``1 − tail_weight + tail_weight · tail_scale``."""
        return tail_spread(self.tail)

    def inflation(self, deficit: float | None) -> float:
        """The factor ``1 + familiarity_gain · log(1 + d)`` of a contact's deficit ``d``."""
        d = 0.0 if deficit is None or not np.isfinite(deficit) else max(float(deficit), 0.0)
        return 1.0 + self.familiarity_gain * float(np.log1p(d))

    def action_inflation(self, untrained_action: Sequence[float] | None) -> float:
        """The widening ``k(a)`` of a push with an action ``(v, ω, T)`` that no discrete
        model was trained on; 1 for None (a trained action)."""
        if untrained_action is None:
            return 1.0
        v, _, duration = (float(x) for x in untrained_action)
        travel = max(abs(v) * duration, MIN_TRAVEL)
        ratio = travel / REFERENCE_TRAVEL
        return float(self.untrained_action_factor * ratio**self.untrained_travel_exponent)

    def check_inflation(self, distance: float | None) -> float:
        """The widening ``g(c) = 1 + check_gain · (c / CHECK_LENGTH)²`` of a prediction whose
        check disagrees with its best prediction by ``distance`` m (None or not finite: the
        check could not run, ``check_missing`` is used)."""
        c = self.check_missing if distance is None or not np.isfinite(distance) else distance
        return 1.0 + self.check_gain * (max(float(c), 0.0) / CHECK_LENGTH) ** 2

    def apply(
        self,
        laplace: FloatArray,
        deficit: float | None = None,
        untrained_action: Sequence[float] | None = None,
    ) -> FloatArray:
        """``(K, 3, 3)`` calibrated covariances of Laplace covariances ``(K, 3, 3)`` of a
        push whose robot–object contact has familiarity ``deficit`` (nats; None: 0);
        ``untrained_action``: the push's action when no discrete model was trained on it
        (:meth:`action_inflation`)."""
        floor = np.diag([self.sigma_xy**2, self.sigma_xy**2, self.sigma_yaw**2])
        factor = self.inflation(deficit) * self.action_inflation(untrained_action)
        out: FloatArray = factor * (self.scale * laplace + floor)
        return out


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
