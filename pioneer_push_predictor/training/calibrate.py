"""Fit the density calibration of the improved predictors on validation predictions.

For each validation push: the true final ``(x, y, yaw)``, the kept predictions ``(k, 3)``
(applied to the true start), their log-likelihoods, Laplace covariances and the
robot–object contact's familiarity deficit. The calibration ``(scale, σ_xy, σ_yaw,
familiarity_gain)`` (:class:`~pioneer_push_predictor.learning.DensityCalibration`)
minimises the mean negative log density of the truths under the mixtures
(:class:`~pioneer_push_predictor.metrics.PlanarMixture`), found by Nelder–Mead over the
logarithms of the four numbers from a start where the floors match the errors' spread
(without deficits, or with ``familiarity=False``, the gain stays 0 and three are fitted).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.optimize import minimize

from pioneer_push_predictor.geometry import wrap_angle
from pioneer_push_predictor.learning import DensityCalibration
from pioneer_push_predictor.metrics import PlanarMixture, score_density
from pioneer_push_predictor.training.errors import TrainingError

#: Bounds of the fitted values: scale, σ_xy (m), σ_yaw (rad), familiarity gain.
BOUNDS = ((1e-3, 1e3), (1e-4, 0.3), (1e-4, 1.0), (1e-4, 1e2))
#: Where the familiarity gain starts.
GAIN_START = 0.5


def fit_calibration(
    truths: Sequence[np.ndarray],
    means: Sequence[np.ndarray],
    log_likelihoods: Sequence[np.ndarray],
    laplace: Sequence[np.ndarray],
    deficits: Sequence[float] | None = None,
    familiarity: bool = True,
) -> tuple[DensityCalibration, dict]:
    """The calibration with the lowest mean NLL, and a record (NLL, coverage before and
    after, on these pushes). ``deficits``: each push's familiarity deficit (nats)."""
    if len(truths) < 5:
        msg = f"the density calibration needs >= 5 validation pushes, got {len(truths)}"
        raise TrainingError(msg)
    t = [np.asarray(x, dtype=np.float64) for x in truths]
    mu = [np.asarray(x, dtype=np.float64) for x in means]
    lap = [np.asarray(x, dtype=np.float64) for x in laplace]
    ll = [np.asarray(x, dtype=np.float64) for x in log_likelihoods]
    dfs = [0.0] * len(t) if deficits is None else [float(x) for x in deficits]
    if len(dfs) != len(t):
        msg = f"the density calibration needs one deficit per push, got {len(dfs)}/{len(t)}"
        raise TrainingError(msg)
    with_gain = familiarity and deficits is not None and any(x > 0.0 for x in dfs)

    def mixtures(cal: DensityCalibration):
        return [PlanarMixture.from_predictions(m, w, cal.apply(c, df))
                for m, w, c, df in zip(mu, ll, lap, dfs, strict=True)]  # fmt: skip

    def nll(cal: DensityCalibration) -> float:
        return float(np.mean([-mix.log_pdf(x)[0] for mix, x in zip(mixtures(cal), t,
                                                                     strict=True)]))  # fmt: skip

    best = np.array([m[0] for m in mu])
    err = np.array([x for x in t]) - best
    err[:, 2] = wrap_angle(err[:, 2])
    start = np.log([1.0, max(np.sqrt(np.mean(err[:, :2] ** 2)), 1e-3),
                    max(np.sqrt(np.mean(err[:, 2] ** 2)), 1e-3), GAIN_START])  # fmt: skip
    n = 4 if with_gain else 3
    start = start[:n]
    lo, hi = np.log([b[0] for b in BOUNDS[:n]]), np.log([b[1] for b in BOUNDS[:n]])

    def objective(z: np.ndarray) -> float:
        z = np.clip(z, lo, hi)
        return nll(DensityCalibration(*np.exp(z)))

    res = minimize(objective, start, method="Nelder-Mead",
                   options={"xatol": 1e-3, "fatol": 1e-4, "maxiter": 150 * n})  # fmt: skip
    chosen = DensityCalibration(*map(float, np.exp(np.clip(res.x, lo, hi))))

    def coverage(cal: DensityCalibration) -> dict:
        pairs = zip(mixtures(cal), t, strict=True)
        s = [score_density(mix, x, rng=i) for i, (mix, x) in enumerate(pairs)]
        return {
            "cover50": float(np.mean([x.cover50 for x in s])),
            "cover90": float(np.mean([x.cover90 for x in s])),
            "nll": float(np.mean([x.nll for x in s])),
        }

    names = ("scale", "sigma_xy", "sigma_yaw", "familiarity_gain")[:n]
    record = {
        "pushes": len(t),
        "start": dict(zip(names, map(float, np.exp(start)), strict=True)),
        "deficit_median": float(np.median(dfs)),
        "deficit_p90": float(np.percentile(dfs, 90)),
        "uncalibrated": coverage(DensityCalibration()),
        "calibrated": coverage(chosen),
        "iterations": int(res.nit),
    }
    return chosen, record
