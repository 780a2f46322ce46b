"""Fit the density calibration of the improved predictors on validation predictions.

For each validation push: the true final ``(x, y, yaw)``, the kept predictions ``(k, 3)``
(applied to the true start), their log-likelihoods, Laplace covariances and the
robot–object contact's familiarity deficit. The calibration ``(scale, σ_xy, σ_yaw,
familiarity_gain, tail_weight, tail_scale)``
(:class:`~pioneer_push_predictor.learning.DensityCalibration`) minimises the mean negative
log density of the truths under the mixtures
(:class:`~pioneer_push_predictor.metrics.PlanarMixture`), found by Nelder–Mead over the
logarithms of the numbers in two stages: first the core alone (one Gaussian per
prediction) from a start where the floors match the errors' spread, then, from that core
narrowed by half, core and tail together (without deficits, or with
``familiarity=False``, the gain stays 0; with ``tails=False`` the second stage is
skipped and the density has no tail).

:func:`fit_action_scaling` fits the two numbers of the widening at untrained actions,
``untrained_action_factor`` and ``untrained_travel_exponent``, on validation pushes over the
action range with the rest of a calibration held fixed.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from scipy.optimize import minimize

from pioneer_push_predictor.geometry import wrap_angle
from pioneer_push_predictor.learning import DensityCalibration
from pioneer_push_predictor.metrics import PlanarMixture, score_density
from pioneer_push_predictor.training.errors import TrainingError

#: Bounds of the fitted core values: scale, σ_xy (m), σ_yaw (rad), familiarity gain.
BOUNDS = ((1e-3, 1e3), (1e-4, 0.3), (1e-4, 1.0), (1e-4, 1e2))
#: Bounds of the tail: its weight and its variance factor.
TAIL_BOUNDS = ((1e-3, 0.5), (1.5, 1e3))
#: Where the familiarity gain starts, and the tail (weight, variance factor).
GAIN_START = 0.5
TAIL_START = (0.2, 10.0)


class _TruthDensity:
    """The mean NLL of the truths under every push's calibrated mixture, all pushes'
    components in one batch (what :meth:`PlanarMixture.log_pdf` computes push by push; the
    fit evaluates it thousands of times)."""

    def __init__(self, truths, means, log_likelihoods, laplace, deficits) -> None:
        self.pushes = len(truths)
        sizes = np.array([len(m) for m in means])
        self.push = np.repeat(np.arange(self.pushes), sizes)
        self.starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        self.laplace = np.concatenate(laplace).reshape(-1, 3, 3)
        diff = np.repeat(np.array(truths), sizes, axis=0) - np.concatenate(means)
        diff[:, 2] = wrap_angle(diff[:, 2])
        self.diff = diff
        mixes = [PlanarMixture.from_predictions(m, w, c) for m, w, c in
                 zip(means, log_likelihoods, laplace, strict=True)]  # fmt: skip
        self.log_w = np.log(np.maximum(np.concatenate([x.weights for x in mixes]), 1e-300))
        self.deficits = np.asarray(deficits, dtype=np.float64)

    def nll(self, cal: DensityCalibration, factors: np.ndarray | None = None) -> float:
        """The mean NLL under ``cal``; ``factors``: a further widening of each push's
        density (its covariances × factor)."""
        per_push = np.array([cal.inflation(d) for d in self.deficits])
        if factors is not None:
            per_push = per_push * np.asarray(factors, dtype=np.float64)
        inflation = per_push[self.push]
        floor = np.diag([cal.sigma_xy**2, cal.sigma_xy**2, cal.sigma_yaw**2])
        cov = inflation[:, None, None] * (cal.scale * self.laplace + floor)
        cov = 0.5 * (cov + np.swapaxes(cov, -1, -2)) + 1e-12 * np.eye(3)
        chol = np.linalg.cholesky(cov)
        logdet = 2.0 * np.log(np.diagonal(chol, axis1=-2, axis2=-1)).sum(-1)
        z = np.linalg.solve(chol, self.diff[..., None])[..., 0]
        q = np.sum(z * z, -1)
        log_k = -0.5 * q - 0.5 * logdet - 1.5 * np.log(2.0 * np.pi) + self.log_w
        weight, scale = cal.tail
        if weight > 0.0:
            wide = -0.5 * q / scale - 0.5 * (logdet + 3.0 * np.log(scale))
            wide += self.log_w - 1.5 * np.log(2.0 * np.pi) + np.log(weight)
            log_k = np.logaddexp(log_k + np.log1p(-weight), wide)
        top = np.maximum.reduceat(log_k, self.starts)
        total = top + np.log(np.add.reduceat(np.exp(log_k - top[self.push]), self.starts))
        return float(-np.mean(total))


def fit_calibration(
    truths: Sequence[np.ndarray],
    means: Sequence[np.ndarray],
    log_likelihoods: Sequence[np.ndarray],
    laplace: Sequence[np.ndarray],
    deficits: Sequence[float] | None = None,
    familiarity: bool = True,
    tails: bool = True,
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
        return [PlanarMixture.from_predictions(m, w, cal.apply(c, df), cal.tail)
                for m, w, c, df in zip(mu, ll, lap, dfs, strict=True)]  # fmt: skip

    nll = _TruthDensity(t, mu, ll, lap, dfs).nll

    best = np.array([m[0] for m in mu])
    err = np.array([x for x in t]) - best
    err[:, 2] = wrap_angle(err[:, 2])
    start = np.log([1.0, max(np.sqrt(np.mean(err[:, :2] ** 2)), 1e-3),
                    max(np.sqrt(np.mean(err[:, 2] ** 2)), 1e-3), GAIN_START])  # fmt: skip
    n = 4 if with_gain else 3
    core_bounds = BOUNDS[:n]

    def calibration(z: np.ndarray, bounds) -> DensityCalibration:
        lo, hi = np.log([b[0] for b in bounds]), np.log([b[1] for b in bounds])
        v = np.exp(np.clip(z, lo, hi))
        core = [*v[:n], *([0.0] * (4 - n))]
        return DensityCalibration(*map(float, core), *map(float, v[n:]))

    def fit(start: np.ndarray, bounds) -> tuple[DensityCalibration, int]:
        res = minimize(lambda z: nll(calibration(z, bounds)), start, method="Nelder-Mead",
                       options={"xatol": 1e-3, "fatol": 1e-4,
                                "maxiter": 150 * len(start)})  # fmt: skip
        return calibration(res.x, bounds), int(res.nit)

    start = start[:n]
    chosen, iterations = fit(start, core_bounds)
    if tails:
        core = np.log([chosen.scale, chosen.sigma_xy, chosen.sigma_yaw,
                       chosen.familiarity_gain][:n])  # fmt: skip
        both = np.concatenate([core + np.log(0.5) * (np.arange(n) < 3), np.log(TAIL_START)])
        with_tail, more = fit(both, core_bounds + TAIL_BOUNDS)
        iterations += more
        if nll(with_tail) < nll(chosen):
            chosen = with_tail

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
        "tails": tails,
        "deficit_median": float(np.median(dfs)),
        "deficit_p90": float(np.percentile(dfs, 90)),
        "uncalibrated": coverage(DensityCalibration()),
        "calibrated": coverage(chosen),
        "iterations": iterations,
    }
    return chosen, record


#: Bounds of the untrained-action widening: its factor and its travel exponent.
ACTION_BOUNDS = ((1e-2, 1e3), (-1.0, 4.0))
#: Travel bands (m) of the untrained-action fit's record (the action range's longest push
#: is 0.3 m/s for 6 s, 1.8 m).
TRAVEL_BANDS = ((0.0, 0.2), (0.2, 0.4), (0.4, 0.8), (0.8, 2.0))


def _action_inputs(truths, means, log_likelihoods, laplace, deficits, actions):
    sizes = {len(truths), len(means), len(log_likelihoods), len(laplace), len(deficits),
             len(actions)}  # fmt: skip
    if len(sizes) != 1:
        msg = f"the untrained-action density needs one of each per push, got sizes {sizes}"
        raise TrainingError(msg)
    return (
        [np.asarray(x, dtype=np.float64) for x in truths],
        [np.asarray(x, dtype=np.float64) for x in means],
        [np.asarray(x, dtype=np.float64) for x in log_likelihoods],
        [np.asarray(x, dtype=np.float64) for x in laplace],
        [float(x) for x in deficits],
        [tuple(float(v) for v in a) for a in actions],
    )


def score_action_density(
    cal: DensityCalibration,
    truths: Sequence[np.ndarray],
    means: Sequence[np.ndarray],
    log_likelihoods: Sequence[np.ndarray],
    laplace: Sequence[np.ndarray],
    deficits: Sequence[float],
    actions: Sequence[Sequence[float]],
) -> dict:
    """cover50, cover90 and mean NLL of the truths of pushes at untrained actions under
    ``cal`` (Laplace covariances uncalibrated), in total and per :data:`TRAVEL_BANDS`."""
    t, mu, ll, lap, dfs, acts = _action_inputs(
        truths, means, log_likelihoods, laplace, deficits, actions
    )
    scores = [
        score_density(
            PlanarMixture.from_predictions(m, w, cal.apply(c, df, a), cal.tail), x, rng=i
        )
        for i, (m, w, c, df, a, x) in enumerate(zip(mu, ll, lap, dfs, acts, t, strict=True))
    ]
    travel = np.array([abs(a[0]) * a[2] for a in acts])
    bands: list[dict] = []
    for lo, hi in TRAVEL_BANDS:
        idx = np.flatnonzero((travel >= lo) & (travel < hi))
        if len(idx):
            bands.append({
                "travel_m": [lo, hi], "pushes": len(idx),
                "cover50": float(np.mean([scores[i].cover50 for i in idx])),
                "cover90": float(np.mean([scores[i].cover90 for i in idx])),
            })  # fmt: skip
    return {
        "pushes": len(scores),
        "cover50": float(np.mean([x.cover50 for x in scores])),
        "cover90": float(np.mean([x.cover90 for x in scores])),
        "nll": float(np.mean([x.nll for x in scores])),
        "by_travel": bands,
    }


def fit_action_scaling(
    base: DensityCalibration,
    truths: Sequence[np.ndarray],
    means: Sequence[np.ndarray],
    log_likelihoods: Sequence[np.ndarray],
    laplace: Sequence[np.ndarray],
    deficits: Sequence[float],
    actions: Sequence[Sequence[float]],
) -> tuple[DensityCalibration, dict]:
    """``base`` with the untrained-action widening ``(untrained_action_factor,
    untrained_travel_exponent)`` that gives the lowest mean NLL of the truths of these
    pushes (each at an untrained action ``(v, ω, T)``; Laplace covariances uncalibrated),
    and a record (:func:`score_action_density` before and after)."""
    if len(truths) < 5:
        msg = f"the untrained-action density needs >= 5 validation pushes, got {len(truths)}"
        raise TrainingError(msg)
    inputs = _action_inputs(truths, means, log_likelihoods, laplace, deficits, actions)
    t, mu, ll, lap, dfs, acts = inputs
    data = _TruthDensity(t, mu, ll, lap, dfs)
    unit = replace(base, untrained_action_factor=1.0, untrained_travel_exponent=0.0)

    def with_scaling(z: np.ndarray) -> DensityCalibration:
        factor = float(np.exp(np.clip(z[0], *np.log(ACTION_BOUNDS[0]))))
        exponent = float(np.clip(z[1], *ACTION_BOUNDS[1]))
        return replace(base, untrained_action_factor=factor, untrained_travel_exponent=exponent)

    def nll(z: np.ndarray) -> float:
        cal = with_scaling(z)
        return data.nll(unit, np.array([cal.action_inflation(a) for a in acts]))

    res = minimize(nll, np.array([0.0, 1.0]), method="Nelder-Mead",
                   options={"xatol": 1e-3, "fatol": 1e-4, "maxiter": 400})  # fmt: skip
    chosen = with_scaling(res.x)
    record = {
        "pushes": len(t),
        "chosen": {"untrained_action_factor": chosen.untrained_action_factor,
                   "untrained_travel_exponent": chosen.untrained_travel_exponent},
        "before": score_action_density(unit, *inputs),
        "after": score_action_density(chosen, *inputs),
        "iterations": int(res.nit),
    }  # fmt: skip
    return chosen, record
