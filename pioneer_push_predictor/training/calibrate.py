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
skipped and the density has no tail). With each push's ``checks`` (m: how far the
prediction's check disagreed with it, None where it could not run) the check gain is
fitted in both stages too, and ``check_missing`` set to the checks' 90th percentile.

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
#: Bounds of the check gain, and where it starts.
CHECK_BOUNDS = ((1e-4, 1e2),)
CHECK_START = 0.5
#: The percentile of the validation pushes' check distances a push without a check gets.
CHECK_MISSING_PERCENTILE = 90.0
#: Bounds of the tail: its weight and its variance factor.
TAIL_BOUNDS = ((1e-3, 0.5), (1.5, 1e3))
#: Where the familiarity gain starts, and the tail (weight, variance factor).
GAIN_START = 0.5
TAIL_START = (0.2, 10.0)


class _TruthDensity:
    """The mean NLL of the truths under every push's calibrated mixture, all pushes'
    components in one batch (what :meth:`PlanarMixture.log_pdf` computes push by push; the
    fit evaluates it thousands of times)."""

    def __init__(self, truths, means, log_likelihoods, laplace, deficits, checks=None) -> None:
        self.pushes = len(truths)
        self.checks = [None] * self.pushes if checks is None else list(checks)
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
        pairs = zip(self.deficits, self.checks, strict=True)
        per_push = np.array([cal.inflation(d) * cal.check_inflation(c) for d, c in pairs])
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


def _checks(checks: Sequence[float | None] | None, pushes: int) -> list[float | None]:
    """One check distance (m) or None per push."""
    if checks is None:
        return [None] * pushes
    if len(checks) != pushes:
        msg = f"the density calibration needs one check per push, got {len(checks)}/{pushes}"
        raise TrainingError(msg)
    return [None if c is None or not np.isfinite(c) else float(c) for c in checks]


def _check_missing(checks: Sequence[float | None]) -> float:
    """The distance a push without a check is widened as: the checks'
    :data:`CHECK_MISSING_PERCENTILE` th percentile (0 without any)."""
    known = [c for c in checks if c is not None]
    return float(np.percentile(known, CHECK_MISSING_PERCENTILE)) if known else 0.0


def fit_calibration(
    truths: Sequence[np.ndarray],
    means: Sequence[np.ndarray],
    log_likelihoods: Sequence[np.ndarray],
    laplace: Sequence[np.ndarray],
    deficits: Sequence[float] | None = None,
    familiarity: bool = True,
    tails: bool = True,
    checks: Sequence[float | None] | None = None,
) -> tuple[DensityCalibration, dict]:
    """The calibration with the lowest mean NLL, and a record (NLL, coverage before and
    after, on these pushes). ``deficits``: each push's familiarity deficit (nats);
    ``checks``: each push's check distance (m; None: no check), None: no check gain."""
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
    chk = _checks(checks, len(t))
    with_check = any(c is not None for c in chk)
    missing = _check_missing(chk)

    def mixtures(cal: DensityCalibration):
        return [PlanarMixture.from_predictions(m, w, cal.check_inflation(ck) * cal.apply(c, df),
                                               cal.tail)
                for m, w, c, df, ck in zip(mu, ll, lap, dfs, chk, strict=True)]  # fmt: skip

    nll = _TruthDensity(t, mu, ll, lap, dfs, chk).nll

    best = np.array([m[0] for m in mu])
    err = np.array([x for x in t]) - best
    err[:, 2] = wrap_angle(err[:, 2])
    start = np.log([1.0, max(np.sqrt(np.mean(err[:, :2] ** 2)), 1e-3),
                    max(np.sqrt(np.mean(err[:, 2] ** 2)), 1e-3), GAIN_START])  # fmt: skip
    n = 4 if with_gain else 3
    m = n + 1 if with_check else n  # the check gain follows the core values
    core_bounds = BOUNDS[:n] + (CHECK_BOUNDS if with_check else ())
    if with_check:
        start = np.concatenate([start, [np.log(CHECK_START)]])

    def calibration(z: np.ndarray, bounds) -> DensityCalibration:
        lo, hi = np.log([b[0] for b in bounds]), np.log([b[1] for b in bounds])
        v = np.exp(np.clip(z, lo, hi))
        core = [*v[:n], *([0.0] * (4 - n))]
        check = {"check_gain": float(v[n]), "check_missing": missing} if with_check else {}
        return DensityCalibration(*map(float, core), *map(float, v[m:]), **check)

    def fit(start: np.ndarray, bounds) -> tuple[DensityCalibration, int]:
        res = minimize(lambda z: nll(calibration(z, bounds)), start, method="Nelder-Mead",
                       options={"xatol": 1e-3, "fatol": 1e-4,
                                "maxiter": 150 * len(start)})  # fmt: skip
        return calibration(res.x, bounds), int(res.nit)

    start = np.concatenate([start[:n], start[4:]])
    chosen, iterations = fit(start, core_bounds)
    if tails:
        core = np.log([chosen.scale, chosen.sigma_xy, chosen.sigma_yaw,
                       chosen.familiarity_gain][:n] + [chosen.check_gain][: m - n])  # fmt: skip
        both = np.concatenate([core + np.log(0.5) * (np.arange(m) < 3), np.log(TAIL_START)])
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

    names = ("scale", "sigma_xy", "sigma_yaw", "familiarity_gain")[:n] + ("check_gain",)[: m - n]
    record = {
        "pushes": len(t),
        "start": dict(zip(names, map(float, np.exp(start)), strict=True)),
        "checks": sum(c is not None for c in chk),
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


def _action_inputs(truths, means, log_likelihoods, laplace, deficits, actions, checks=None):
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
        _checks(checks, len(truths)),
    )


def score_action_density(
    cal: DensityCalibration,
    truths: Sequence[np.ndarray],
    means: Sequence[np.ndarray],
    log_likelihoods: Sequence[np.ndarray],
    laplace: Sequence[np.ndarray],
    deficits: Sequence[float],
    actions: Sequence[Sequence[float]],
    checks: Sequence[float | None] | None = None,
) -> dict:
    """cover50, cover90 and mean NLL of the truths of pushes at untrained actions under
    ``cal`` (Laplace covariances uncalibrated; ``checks``: their check distances), in total
    and per :data:`TRAVEL_BANDS`."""
    t, mu, ll, lap, dfs, acts, chk = _action_inputs(
        truths, means, log_likelihoods, laplace, deficits, actions, checks
    )
    pushes = zip(mu, ll, lap, dfs, acts, chk, t, strict=True)
    scores = [
        score_density(
            PlanarMixture.from_predictions(
                m, w, cal.check_inflation(ck) * cal.apply(c, df, a), cal.tail
            ), x, rng=i,
        )
        for i, (m, w, c, df, a, ck, x) in enumerate(pushes)
    ]  # fmt: skip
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
    checks: Sequence[float | None] | None = None,
) -> tuple[DensityCalibration, dict]:
    """``base`` with the untrained-action widening ``(untrained_action_factor,
    untrained_travel_exponent)`` that gives the lowest mean NLL of the truths of these
    pushes (each at an untrained action ``(v, ω, T)``; Laplace covariances uncalibrated),
    and a record (:func:`score_action_density` before and after)."""
    if len(truths) < 5:
        msg = f"the untrained-action density needs >= 5 validation pushes, got {len(truths)}"
        raise TrainingError(msg)
    inputs = _action_inputs(truths, means, log_likelihoods, laplace, deficits, actions, checks)
    t, mu, ll, lap, dfs, acts, chk = inputs
    data = _TruthDensity(t, mu, ll, lap, dfs, chk)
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
