"""Product KDEs: integrate to one, sampling, neighbour search = dense, log space, errors."""

import numpy as np
import pytest

from pioneer_push_predictor.density import (
    LOG_S3_AREA,
    DensityError,
    GaussianBlock,
    ProductKDE,
    QuaternionBlock,
)
from pioneer_push_predictor.geometry import quat_angle, random_quats


def _se3_r2_kde(k=5, seed=0, sigma_p=0.05, kappa=10.0, sigma_r=(0.1, 0.05), cutoff=5.0):
    gen = np.random.default_rng(seed)
    blocks = (
        GaussianBlock(gen.uniform(-0.1, 0.1, size=(k, 3)), sigma_p),
        QuaternionBlock(random_quats(gen, (k,)), kappa),
        GaussianBlock(gen.uniform(0.0, 0.3, size=(k, 2)), np.array(sigma_r)),
    )
    return ProductKDE.from_weights(blocks, gen.uniform(0.1, 1.0, size=k), cutoff=cutoff)


def test_se3_r2_density_integrates_to_one():
    kde = _se3_r2_kde(sigma_p=0.08, kappa=3.0, sigma_r=(0.15, 0.1))
    gen = np.random.default_rng(10)
    n = 400_000
    half = 0.1 + 5 * 0.08
    p = gen.uniform(-half, half, size=(n, 3))
    q = random_quats(gen, (n,))
    r = gen.uniform(-0.75, 1.05, size=(n, 2))
    volume = (2 * half) ** 3 * np.exp(LOG_S3_AREA) * 1.8**2
    values = np.exp(kde.log_density(p, q, r, neighbours=False)) * volume
    stderr = values.std() / np.sqrt(n)
    assert values.mean() == pytest.approx(1.0, abs=max(4 * stderr, 0.02))


def test_se3_se3_r2_density_integrates_to_one_by_importance_sampling():
    gen = np.random.default_rng(11)
    k = 4
    blocks = (
        GaussianBlock(gen.normal(scale=0.05, size=(k, 3)), 0.02),
        QuaternionBlock(random_quats(gen, (k,)), 20.0),
        GaussianBlock(gen.normal(size=(k, 2)), [0.3, 0.2]),
        GaussianBlock(gen.normal(scale=0.1, size=(k, 3)), 0.03),
        QuaternionBlock(random_quats(gen, (k,)), 5.0),
    )
    kde = ProductKDE(blocks)
    # Proposal: a wider copy of the same mixture; E_g[p/g] = ∫p = 1.
    wide = ProductKDE(
        (
            GaussianBlock(blocks[0].centres, 0.04),
            QuaternionBlock(blocks[1].centres, 5.0),
            GaussianBlock(blocks[2].centres, [0.6, 0.4]),
            GaussianBlock(blocks[3].centres, 0.06),
            QuaternionBlock(blocks[4].centres, 1.0),
        )
    )
    xs, _ = wide.sample(200_000, gen)
    ratio = np.exp(kde.log_density(*xs) - wide.log_density(*xs))
    assert ratio.mean() == pytest.approx(1.0, abs=0.05)


def test_neighbour_search_equals_dense_evaluation():
    kde = _se3_r2_kde(k=2000, seed=2, sigma_p=0.01, cutoff=6.0)
    (p, q, r), _ = kde.sample(500, rng=3)
    tree = kde.log_density(p, q, r, neighbours=True)
    dense = kde.log_density(p, q, r, neighbours=False)
    # Truncation only drops kernels beyond the cut-off: a lower bound, tight on the support.
    assert np.all(tree <= dense + 1e-9)
    np.testing.assert_allclose(tree, dense, atol=1e-4)
    # Anywhere (uniform queries), the dropped mass is small.
    gen = np.random.default_rng(3)
    p = gen.uniform(-0.12, 0.12, size=(500, 3))
    q = random_quats(gen, (500,))
    r = gen.uniform(0.0, 0.3, size=(500, 2))
    tree = kde.log_density(p, q, r, neighbours=True)
    dense = kde.log_density(p, q, r, neighbours=False)
    assert np.all(tree <= dense + 1e-9)
    np.testing.assert_allclose(tree, dense, atol=0.2)


def test_far_queries_stay_finite_with_the_nearest_kernel():
    kde = _se3_r2_kde(k=500, seed=4, sigma_p=0.005, kappa=500.0)
    p = np.array([[10.0, 10.0, 10.0]])
    q = np.array([[0.0, 0.0, 0.0, 1.0]])
    r = np.array([[5.0, 5.0]])
    tree = kde.log_density(p, q, r, neighbours=True)
    dense = kde.log_density(p, q, r, neighbours=False)
    assert np.all(np.isfinite(tree)) and np.all(np.isfinite(dense))
    assert tree[0] < -1e5
    assert tree[0] <= dense[0] + 1e-6  # lower bound: the nearest kernel only


def test_batched_equals_one_at_a_time():
    kde = _se3_r2_kde(k=50, seed=5)
    xs, _ = kde.sample(20, rng=6)
    batched = kde.log_density(*xs)
    single = [kde.log_density(*(x[i : i + 1] for x in xs))[0] for i in range(20)]
    np.testing.assert_allclose(batched, single, rtol=1e-12)


def test_samples_reproduce_the_kernel_spread():
    mu = np.array([[0.1, -0.2, 0.3]])
    q0 = random_quats(7, (1,))
    kde = ProductKDE((GaussianBlock(mu, 0.02), QuaternionBlock(q0, 200.0)))
    (p, q), index = kde.sample(20_000, rng=8)
    assert np.all(index == 0)
    np.testing.assert_allclose(p.mean(0), mu[0], atol=1e-3)
    np.testing.assert_allclose(p.std(0), 0.02, rtol=0.05)
    angles = quat_angle(q, q0)
    # Per-axis spread 2/√κ, so the angle's RMS is √3 · 2/√κ.
    assert np.sqrt(np.mean(angles**2)) == pytest.approx(np.sqrt(3) * 2 / np.sqrt(200), rel=0.1)


def test_sampling_follows_the_weights_and_is_seeded():
    blocks = (GaussianBlock(np.array([[0.0], [1.0], [2.0]]), 0.01),)
    kde = ProductKDE.from_weights(blocks, [0.7, 0.2, 0.1])
    _, index = kde.sample(30_000, rng=9)
    np.testing.assert_allclose(np.bincount(index) / 30_000, [0.7, 0.2, 0.1], atol=0.01)
    a, _ = kde.sample(10, rng=1)
    b, _ = kde.sample(10, rng=1)
    np.testing.assert_array_equal(a[0], b[0])


def test_errors_are_clear():
    good = GaussianBlock(np.zeros((3, 2)), 1.0)
    with pytest.raises(DensityError, match="same non-zero number"):
        ProductKDE((good, GaussianBlock(np.zeros((2, 2)), 1.0)))
    with pytest.raises(DensityError, match="bandwidths"):
        GaussianBlock(np.zeros((3, 2)), [1.0, -1.0])
    with pytest.raises(DensityError, match=r"\(K, 4\)"):
        QuaternionBlock(np.zeros((3, 3)), 1.0)
    with pytest.raises(DensityError, match="not all zero"):
        ProductKDE.from_weights((good,), [0.0, 0.0, 0.0])
    kde = ProductKDE((good,))
    with pytest.raises(DensityError, match="one per block"):
        kde.log_density(np.zeros((1, 2)), np.zeros((1, 2)))
    with pytest.raises(DensityError, match=r"\(Q, 2\)"):
        kde.log_density(np.zeros((1, 3)))
