"""Kernels: normalisation (Monte Carlo), spread of samples, antipodal symmetry, log space."""

import numpy as np
import pytest
from scipy.special import iv, ive

from pioneer_push_predictor.density import (
    LOG_S3_AREA,
    DensityError,
    angle_from_kappa,
    kappa_from_angle,
    log_antipodal_vmf,
    log_gaussian,
    log_vmf_normalizer,
    sample_antipodal_vmf,
    sample_vmf_about_identity,
    scott_bandwidth,
)
from pioneer_push_predictor.geometry import quat_angle, quat_multiply, random_quats


@pytest.mark.parametrize("kappa", [0.5, 3.0, 30.0])
def test_vmf_normalizer_matches_bessel_formula(kappa):
    expected = np.log(kappa / (4 * np.pi**2 * iv(1, kappa)))
    assert log_vmf_normalizer(kappa) == pytest.approx(expected, rel=1e-12)


def test_vmf_normalizer_is_stable_for_huge_and_tiny_kappa():
    assert np.isfinite(log_vmf_normalizer(1e6))
    assert log_vmf_normalizer(0.0) == pytest.approx(-LOG_S3_AREA)
    assert log_vmf_normalizer(1e-6) == pytest.approx(-LOG_S3_AREA, abs=1e-5)
    with pytest.raises(DensityError, match="concentration"):
        log_vmf_normalizer(-1.0)


@pytest.mark.parametrize("kappa", [1.0, 8.0, 25.0])
def test_antipodal_vmf_integrates_to_one_on_s3(kappa):
    q = random_quats(np.random.default_rng(0), (400_000,))
    mu = random_quats(1)
    values = np.exp(log_antipodal_vmf(q, mu, kappa))
    integral = values.mean() * np.exp(LOG_S3_AREA)
    stderr = values.std() / np.sqrt(len(q)) * np.exp(LOG_S3_AREA)
    assert integral == pytest.approx(1.0, abs=max(4 * stderr, 0.01))


def test_antipodal_symmetry_and_rotation_equivalence():
    gen = np.random.default_rng(1)
    q = random_quats(gen, (50,))
    mu = random_quats(gen, (50,))
    for kappa in (0.1, 10.0, 500.0):
        a = log_antipodal_vmf(q, mu, kappa)
        np.testing.assert_allclose(a, log_antipodal_vmf(-q, mu, kappa), rtol=1e-12)
        np.testing.assert_allclose(a, log_antipodal_vmf(q, -mu, kappa), rtol=1e-12)


def test_antipodal_vmf_log_space_never_underflows():
    mu = np.array([0.0, 0.0, 0.0, 1.0])
    far = np.array([1.0, 0.0, 0.0, 0.0])  # 180° away
    value = log_antipodal_vmf(far, mu, 1e5)
    assert np.isfinite(value) and value < -1e4
    # Peak value matches the closed form for large κ: log C4 + κ.
    assert log_antipodal_vmf(mu, mu, 1e5) == pytest.approx(
        log_vmf_normalizer(1e5) + 1e5 - np.log(2)
    )


@pytest.mark.parametrize("kappa", [2.0, 50.0, 400.0])
def test_vmf_samples_have_the_mean_resultant_length(kappa):
    q = sample_vmf_about_identity(kappa, 40_000, rng=3)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0)
    expected = ive(2, kappa) / ive(1, kappa)  # E[μᵀq] of a vMF on S³: I₂(κ)/I₁(κ)
    assert q[:, 3].mean() == pytest.approx(expected, rel=0.01)


def test_vmf_sample_spread_about_a_mean():
    gen = np.random.default_rng(4)
    mu = random_quats(gen)
    kappa = kappa_from_angle(np.deg2rad(8.0))
    assert angle_from_kappa(kappa) == pytest.approx(np.deg2rad(8.0))
    samples = sample_antipodal_vmf(np.broadcast_to(mu, (20_000, 4)), kappa, gen)
    # Both signs occur (antipodal pair), same rotations.
    assert 0.4 < np.mean(samples @ mu > 0) < 0.6
    delta = quat_multiply(mu * [-1, -1, -1, 1], samples)
    rotvec_axis_std = np.sqrt(np.mean((2 * np.arcsin(np.abs(delta[:, :3]))) ** 2, axis=0))
    np.testing.assert_allclose(rotvec_axis_std, np.deg2rad(8.0), rtol=0.1)
    assert np.median(quat_angle(samples, mu)) < np.deg2rad(20)


def test_log_gaussian_matches_closed_form_and_integrates():
    x = np.array([[0.1, -0.2, 0.3]])
    sigma = np.array([0.1, 0.2, 0.3])
    expected = -0.5 * np.sum((x / sigma) ** 2) - np.log(sigma).sum() - 1.5 * np.log(2 * np.pi)
    assert log_gaussian(x, 0.0, sigma)[0] == pytest.approx(expected)
    gen = np.random.default_rng(5)
    pts = gen.uniform(-1.0, 1.0, size=(200_000, 2))
    integral = np.exp(log_gaussian(pts, [0.1, 0.0], 0.15)).mean() * 4.0
    assert integral == pytest.approx(1.0, abs=0.02)
    with pytest.raises(DensityError, match="bandwidth"):
        log_gaussian(x, 0.0, 0.0)


def test_scott_bandwidth():
    values = np.random.default_rng(6).normal(scale=[1.0, 0.01], size=(1000, 2))
    sigma = scott_bandwidth(values, factor=2.0)
    np.testing.assert_allclose(sigma, 2.0 * 1000 ** (-1 / 6) * np.array([1.0, 0.01]), rtol=0.1)
    assert np.all(scott_bandwidth(np.zeros((10, 2))) > 0)
    with pytest.raises(DensityError, match="Scott"):
        scott_bandwidth(np.zeros((1, 2)))
