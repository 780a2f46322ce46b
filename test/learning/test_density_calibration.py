"""The density calibration: the familiarity-dependent inflation, the heavy tail, and
their fit."""

from __future__ import annotations

import numpy as np
import pytest

from pioneer_push_predictor.learning import DensityCalibration
from pioneer_push_predictor.metrics import PlanarMixture, score_density
from pioneer_push_predictor.training import fit_calibration


def test_without_gain_the_deficit_changes_nothing():
    lap = np.broadcast_to(np.diag([1e-4, 2e-4, 3e-3]), (2, 3, 3))
    cal = DensityCalibration(2.0, 0.01, 0.05)
    assert np.allclose(cal.apply(lap, 7.0), cal.apply(lap))
    assert np.allclose(cal.apply(lap), 2.0 * lap + np.diag([1e-4, 1e-4, 2.5e-3]))


def test_the_inflation_grows_with_the_log_of_the_deficit():
    cal = DensityCalibration(1.0, 0.0, 0.0, familiarity_gain=2.0)
    lap = np.eye(3)[None] * 1e-4
    assert cal.inflation(0.0) == 1.0 and cal.inflation(None) == 1.0
    assert cal.inflation(float("nan")) == 1.0 and cal.inflation(-3.0) == 1.0
    assert cal.inflation(np.e - 1.0) == pytest.approx(3.0)
    assert np.allclose(cal.apply(lap, np.e - 1.0), 3.0 * lap)


def test_negative_values_are_refused():
    with pytest.raises(ValueError, match="non-negative"):
        DensityCalibration(1.0, 0.0, 0.0, familiarity_gain=-1.0)


def _pushes(gain: float, n: int, rng: np.random.Generator):
    """Synthetic validation pushes: one kept prediction at the origin with a Laplace σ of
    1 cm / 0.05 rad; the truth scattered with that σ inflated by the true ``gain``."""
    lap = np.diag([1e-4, 1e-4, 2.5e-3])
    deficits = np.where(rng.random(n) < 0.5, 0.0, rng.exponential(5.0, n))
    truths, means, lls, laps = [], [], [], []
    for d in deficits:
        cov = (1.0 + gain * np.log1p(d)) * lap
        truths.append(rng.multivariate_normal(np.zeros(3), cov))
        means.append(np.zeros((1, 3)))
        lls.append(np.zeros(1))
        laps.append(lap[None].copy())
    return truths, means, lls, laps, list(deficits)


def _cover90(cal, truths, means, lls, laps, deficits, select):
    out = []
    for i in np.flatnonzero(select):
        cov = cal.apply(laps[i], deficits[i])
        mix = PlanarMixture.from_predictions(means[i], lls[i], cov, cal.tail)
        out.append(score_density(mix, truths[i], rng=int(i)).cover90)
    return float(np.mean(out))


def test_the_fit_finds_the_gain_and_covers_familiar_and_unfamiliar_pushes():
    rng = np.random.default_rng(3)
    truths, means, lls, laps, deficits = _pushes(3.0, 120, rng)
    cal, record = fit_calibration(truths, means, lls, laps, deficits)
    assert 1.5 < cal.familiarity_gain < 6.0
    one_scale, _ = fit_calibration(truths, means, lls, laps, deficits, familiarity=False)
    assert one_scale.familiarity_gain == 0.0
    assert record["calibrated"]["nll"] < record["uncalibrated"]["nll"]
    # Fresh pushes of the same kind: covered as often as the 90 % region says, both where
    # the contact was familiar and where it was not; one scale for all misses one of them.
    test = _pushes(3.0, 120, np.random.default_rng(4))
    unfamiliar = np.log1p(np.asarray(test[4])) > 1.5
    for select in (~unfamiliar, unfamiliar):
        assert 0.8 <= _cover90(cal, *test, select) <= 0.98
    worst = min(_cover90(one_scale, *test, s) for s in (~unfamiliar, unfamiliar))
    assert worst < 0.8


def test_without_deficits_three_numbers_are_fitted():
    rng = np.random.default_rng(5)
    truths, means, lls, laps, _ = _pushes(0.0, 60, rng)
    cal, record = fit_calibration(truths, means, lls, laps)
    assert cal.familiarity_gain == 0.0 and "familiarity_gain" not in record["start"]


def test_the_tail_is_a_wider_share_of_each_prediction():
    means = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.5]])
    cov = np.broadcast_to(np.diag([1e-4, 1e-4, 1e-3]), (2, 3, 3)).copy()
    ll = np.log([0.75, 0.25])
    plain = PlanarMixture.from_predictions(means, ll, cov)
    tailed = PlanarMixture.from_predictions(means, ll, cov, (0.2, 25.0))
    assert len(tailed.weights) == 4 and tailed.weights.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(tailed.weights, [0.6, 0.2, 0.15, 0.05])
    wide = PlanarMixture.from_predictions(means, ll, 25.0 * cov)
    x = np.array([[0.0, 0.0, 0.0], [0.05, 0.02, 0.1], [0.3, -0.2, 2.0]])
    expected = np.logaddexp(np.log(0.8) + plain.log_pdf(x), np.log(0.2) + wide.log_pdf(x))
    np.testing.assert_allclose(tailed.log_pdf(x), expected)
    cal = DensityCalibration(tail_weight=0.2, tail_scale=25.0)
    assert cal.tail == (0.2, 25.0) and cal.spread() == pytest.approx(0.8 + 0.2 * 25.0)
    assert DensityCalibration().spread() == 1.0
    with pytest.raises(ValueError, match="tail"):
        DensityCalibration(tail_weight=1.0)
    with pytest.raises(ValueError, match="tail"):
        DensityCalibration(tail_scale=0.5)
    with pytest.raises(ValueError, match="tail"):
        PlanarMixture.from_predictions(means, ll, cov, (-0.1, 2.0))


def _heavy_tailed(n: int, rng: np.random.Generator):
    """Pushes whose errors are a Laplace-σ Gaussian 80 % of the time and 6 × wider 20 %."""
    lap = np.diag([1e-4, 1e-4, 2.5e-3])
    truths = [rng.multivariate_normal(np.zeros(3), (36.0 if rng.random() < 0.2 else 1.0) * lap)
              for _ in range(n)]  # fmt: skip
    return truths, [np.zeros((1, 3))] * n, [np.zeros(1)] * n, [lap[None].copy()] * n


def _coverage(cal, truths, means, lls, laps):
    s = [
        score_density(PlanarMixture.from_predictions(m, w, cal.apply(c), cal.tail), t, rng=i)
        for i, (t, m, w, c) in enumerate(zip(truths, means, lls, laps, strict=True))
    ]
    return np.mean([x.cover50 for x in s]), np.mean([x.cover90 for x in s])


def test_on_heavy_tailed_errors_the_tail_makes_both_regions_right():
    train = _heavy_tailed(300, np.random.default_rng(7))
    cal, record = fit_calibration(*train)
    assert 0.1 < cal.tail_weight < 0.35 and 15.0 < cal.tail_scale < 80.0
    one, _ = fit_calibration(*train, tails=False)
    assert one.tail_weight == 0.0 and not _["tails"]
    assert record["calibrated"]["nll"] < _["calibrated"]["nll"]
    # Fresh pushes: with the tail the 50 % and the 90 % regions hold what they say; one
    # Gaussian fitted to the same pushes is too wide for the core.
    test = _heavy_tailed(300, np.random.default_rng(8))
    c50, c90 = _coverage(cal, *test)
    assert 0.4 <= c50 <= 0.6 and 0.85 <= c90 <= 0.95
    assert _coverage(one, *test)[0] > 0.6


def test_the_fits_batched_nll_is_the_mixtures_push_by_push():
    from pioneer_push_predictor.training.calibrate import _TruthDensity

    rng = np.random.default_rng(11)
    truths, means, lls, laps, deficits = [], [], [], [], []
    for k in (1, 3, 10):  # pushes with different numbers of kept predictions
        means.append(rng.normal(0.0, [0.02, 0.02, 0.3], size=(k, 3)))
        truths.append(rng.normal(0.0, [0.03, 0.03, 0.4]))
        lls.append(rng.normal(0.0, 2.0, size=k))
        laps.append(np.broadcast_to(np.diag([1e-4, 2e-4, 3e-3]), (k, 3, 3)).copy())
        deficits.append(float(rng.exponential(3.0)))
    batch = _TruthDensity(truths, means, lls, laps, deficits)
    for cal in (
        DensityCalibration(1.5, 0.01, 0.05, 2.0),
        DensityCalibration(0.4, 0.002, 0.01, 3.0, tail_weight=0.2, tail_scale=30.0),
    ):
        one_by_one = np.mean([
            -PlanarMixture.from_predictions(m, w, cal.apply(c, d), cal.tail).log_pdf(t)[0]
            for t, m, w, c, d in zip(truths, means, lls, laps, deficits, strict=True)
        ])  # fmt: skip
        assert batch.nll(cal) == pytest.approx(one_by_one, rel=1e-9)


def test_untrained_actions_widen_with_the_travel():
    cal = DensityCalibration(untrained_action_factor=4.0, untrained_travel_exponent=1.5)
    lap = np.eye(3)[None] * 1e-4
    assert cal.action_inflation(None) == 1.0
    assert cal.action_inflation((0.1, 0.2, 4.0)) == pytest.approx(4.0)  # 0.4 m
    assert cal.action_inflation((0.2, 0.0, 4.0)) == pytest.approx(4.0 * 2.0**1.5)  # 0.8 m
    assert cal.action_inflation((0.0, 0.3, 2.0)) == cal.action_inflation((0.001, 0.0, 1.0))
    assert np.allclose(cal.apply(lap, None, (0.2, 0.0, 4.0)), 4.0 * 2.0**1.5 * lap)
    assert np.allclose(cal.apply(lap), lap)
    # A calibration without the widening (every model calibrated before) widens nothing.
    assert DensityCalibration().action_inflation((0.3, 0.0, 6.0)) == 1.0
    with pytest.raises(ValueError, match="untrained-action factor"):
        DensityCalibration(untrained_action_factor=0.0)
    with pytest.raises(ValueError, match="untrained-action factor"):
        DensityCalibration(untrained_travel_exponent=float("nan"))


def _action_pushes(factor: float, exponent: float, n: int, rng: np.random.Generator):
    """Synthetic pushes at untrained actions: one prediction at the origin with a Laplace σ
    of 1 cm / 0.05 rad, the truth scattered with that covariance × factor · (vT/0.4)^exp."""
    lap = np.diag([1e-4, 1e-4, 2.5e-3])
    actions = [(float(v), 0.0, float(t)) for v, t in
               zip(rng.uniform(0.05, 0.3, n), rng.uniform(1.0, 6.0, n), strict=True)]  # fmt: skip
    truths = [rng.multivariate_normal(np.zeros(3), factor * (v * t / 0.4) ** exponent * lap)
              for v, _, t in actions]  # fmt: skip
    return truths, [np.zeros((1, 3))] * n, [np.zeros(1)] * n, [lap[None]] * n, [0.0] * n, actions


def test_the_action_fit_finds_the_widening_and_covers_short_and_long_pushes():
    from pioneer_push_predictor.training.calibrate import fit_action_scaling

    base = DensityCalibration(1.0, 0.0, 0.0, familiarity_gain=2.0)
    pushes = _action_pushes(4.0, 1.5, 600, np.random.default_rng(5))
    chosen, record = fit_action_scaling(base, *pushes)
    assert chosen.untrained_action_factor == pytest.approx(4.0, rel=0.2)
    assert chosen.untrained_travel_exponent == pytest.approx(1.5, abs=0.2)
    # The rest of the calibration is kept as it was.
    assert (chosen.scale, chosen.familiarity_gain) == (base.scale, base.familiarity_gain)
    assert record["before"]["cover90"] < 0.7
    assert 0.85 <= record["after"]["cover90"] <= 0.95
    assert record["after"]["nll"] < record["before"]["nll"]
    bands = record["after"]["by_travel"]
    assert len(bands) == 4 and sum(b["pushes"] for b in bands) == 600
    assert all(b["cover90"] >= 0.8 for b in bands)


def test_the_action_fit_refuses_too_few_or_mismatched_pushes():
    from pioneer_push_predictor.training import TrainingError
    from pioneer_push_predictor.training.calibrate import fit_action_scaling

    pushes = _action_pushes(2.0, 1.0, 3, np.random.default_rng(0))
    with pytest.raises(TrainingError, match=">= 5 validation pushes"):
        fit_action_scaling(DensityCalibration(), *pushes)
    truths, means, lls, laps, deficits, actions = _action_pushes(
        2.0, 1.0, 8, np.random.default_rng(0)
    )
    with pytest.raises(TrainingError, match="one of each per push"):
        fit_action_scaling(DensityCalibration(), truths, means, lls, laps, deficits, actions[:5])


def test_the_check_widening_grows_with_the_square_of_the_disagreement():
    from pioneer_push_predictor.learning.calibration import CHECK_LENGTH

    cal = DensityCalibration(1.0, 0.0, 0.0, check_gain=2.0, check_missing=2 * CHECK_LENGTH)
    assert cal.check_inflation(0.0) == 1.0
    assert cal.check_inflation(CHECK_LENGTH) == pytest.approx(3.0)
    assert cal.check_inflation(None) == pytest.approx(9.0)
    assert cal.check_inflation(float("nan")) == pytest.approx(9.0)
    assert DensityCalibration().check_inflation(0.5) == 1.0


def test_the_fit_finds_the_check_gain_where_the_error_follows_the_check():
    """Truths scattered with the Laplace σ widened by ``1 + 3 (c / 1 cm)²``: the fit with
    the checks finds a gain near 3 and beats the fit without them."""
    rng = np.random.default_rng(5)
    lap = np.diag([1e-4, 1e-4, 2.5e-3])
    n = 400
    checks = rng.exponential(0.015, n)
    truths, means, lls, laps = [], [], [], []
    for c in checks:
        cov = (1.0 + 3.0 * (c / 0.01) ** 2) * lap
        truths.append(rng.multivariate_normal(np.zeros(3), cov))
        means.append(np.zeros((1, 3)))
        lls.append(np.zeros(1))
        laps.append(lap[None].copy())
    checks_or_none = [None, *checks[1:]]
    cal, record = fit_calibration(truths, means, lls, laps, tails=False, checks=checks_or_none)
    blind, blind_record = fit_calibration(truths, means, lls, laps, tails=False)
    assert 1.5 < cal.check_gain < 6.0 and 0.5 < cal.scale < 2.0
    assert blind.check_gain == 0.0
    assert cal.check_missing == pytest.approx(np.percentile(checks[1:], 90.0))
    assert record["checks"] == n - 1
    assert record["calibrated"]["nll"] < blind_record["calibrated"]["nll"] - 0.3
