"""Weighted product-kernel density estimates, evaluated in log space (paper §III-C).

A :class:`ProductKDE` has ``K`` kernels; each kernel is a product over *blocks*, each block
one factor of the space:

- :class:`GaussianBlock`: ``R^d`` with a diagonal Gaussian (positions: ``d = 3``, σ in m;
  curvature descriptors: ``d = 2``);
- :class:`QuaternionBlock`: unit quaternions ``[qx, qy, qz, qw]`` with the antipodal vMF.

So ``SE(3) × R²`` is ``(GaussianBlock(3), QuaternionBlock, GaussianBlock(2))`` and
``SE(3) × SE(3) × R²`` adds another position and quaternion block. A query is a tuple of
arrays, one per block, with a common leading batch ``(Q, ...)``.

Cost: with many kernels, the first block (which must be Gaussian) is searched with a KD-tree
(scipy ``cKDTree`` on ``x / σ``) and only kernels within ``cutoff`` standard deviations are
summed. A query with no kernel that close gets the exact contribution of its nearest kernel
(a tight lower bound), so a log density is always finite: no ``−inf``, no NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from pioneer_push_predictor.density.errors import DensityError
from pioneer_push_predictor.density.kernels import (
    gaussian_log_normalizer,
    log_antipodal_vmf_from_dot,
    sample_antipodal_vmf,
)
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.rng import RngLike, as_generator

#: Kernels farther than this many σ (first block) are skipped by the neighbour search.
DEFAULT_CUTOFF = 5.0
#: With at most this many kernels, every query is evaluated against every kernel.
DENSE_MAX_KERNELS = 256
#: Dense evaluation works in chunks of about this many (query, kernel) pairs.
DENSE_CHUNK_PAIRS = 2_000_000


@dataclass(frozen=True)
class GaussianBlock:
    """``K`` Gaussian kernel centres ``(K, d)`` with bandwidths ``σ`` ``(d,)`` (given as a
    float: the same σ in every dimension; stored as ``(d,)``)."""

    centres: FloatArray
    sigma: FloatArray | float

    def __post_init__(self) -> None:
        c = np.asarray(self.centres, dtype=np.float64)
        if c.ndim != 2:
            msg = f"Gaussian block centres must be (K, d), got {c.shape}"
            raise DensityError(msg)
        s = np.broadcast_to(np.asarray(self.sigma, dtype=np.float64), (c.shape[1],)).copy()
        if np.any(~np.isfinite(s)) or np.any(s <= 0.0):
            msg = f"Gaussian bandwidths must be finite and > 0, got {self.sigma!r}"
            raise DensityError(msg)
        object.__setattr__(self, "centres", c)
        object.__setattr__(self, "sigma", s)

    @property
    def dim(self) -> int:
        return int(self.centres.shape[1])

    def log_kernel_pairs(self, x: FloatArray, qi: np.ndarray, ki: np.ndarray) -> FloatArray:
        # np.take: the same rows as x[qi], gathered about twice as fast.
        z = (np.take(x, qi, axis=0) - np.take(self.centres, ki, axis=0)) / self.sigma
        out: FloatArray = -0.5 * np.einsum("ij,ij->i", z, z) + gaussian_log_normalizer(
            self.sigma, self.dim
        )
        return out

    def log_kernel_matrix(self, x: FloatArray) -> FloatArray:
        xs = x / self.sigma
        cs = self.centres / self.sigma
        d2 = (xs * xs).sum(-1)[:, None] + (cs * cs).sum(-1)[None, :] - 2.0 * xs @ cs.T
        out: FloatArray = -0.5 * np.maximum(d2, 0.0) + gaussian_log_normalizer(
            self.sigma, self.dim
        )
        return out

    def sample(self, index: np.ndarray, gen: np.random.Generator) -> FloatArray:
        c = self.centres[index]
        out: FloatArray = c + gen.normal(size=c.shape) * self.sigma
        return out

    def check_query(self, x: ArrayLike) -> FloatArray:
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != self.dim:
            msg = f"query for a {self.dim}-D Gaussian block must be (Q, {self.dim}), got {x.shape}"
            raise DensityError(msg)
        return x


@dataclass(frozen=True)
class QuaternionBlock:
    """``K`` antipodal vMF kernels on unit quaternions ``(K, 4)`` with concentration ``κ``."""

    centres: FloatArray
    kappa: float

    def __post_init__(self) -> None:
        c = np.asarray(self.centres, dtype=np.float64)
        if c.ndim != 2 or c.shape[1] != 4:
            msg = f"quaternion block centres must be (K, 4), got {c.shape}"
            raise DensityError(msg)
        if not np.isfinite(self.kappa) or self.kappa < 0.0:
            msg = f"vMF concentration must be finite and >= 0, got {self.kappa!r}"
            raise DensityError(msg)
        object.__setattr__(self, "centres", c / np.linalg.norm(c, axis=1, keepdims=True))
        object.__setattr__(self, "kappa", float(self.kappa))

    dim = 4

    def log_kernel_pairs(self, x: FloatArray, qi: np.ndarray, ki: np.ndarray) -> FloatArray:
        dot = np.einsum("ij,ij->i", np.take(x, qi, axis=0), np.take(self.centres, ki, axis=0))
        return log_antipodal_vmf_from_dot(dot, self.kappa)

    def log_kernel_matrix(self, x: FloatArray) -> FloatArray:
        return log_antipodal_vmf_from_dot(x @ self.centres.T, self.kappa)

    def sample(self, index: np.ndarray, gen: np.random.Generator) -> FloatArray:
        return sample_antipodal_vmf(self.centres[index], self.kappa, gen)

    def check_query(self, x: ArrayLike) -> FloatArray:
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 2 or x.shape[1] != 4:
            msg = f"query for a quaternion block must be (Q, 4), got {x.shape}"
            raise DensityError(msg)
        unit: FloatArray = x / np.linalg.norm(x, axis=1, keepdims=True)
        return unit


Block = GaussianBlock | QuaternionBlock


def logsumexp_rows(a: FloatArray, axis: int = -1) -> FloatArray:
    """``log Σ exp(a)`` along ``axis``, stable; ``−inf`` only for all-``−inf`` rows."""
    m = np.max(a, axis=axis, keepdims=True)
    m_safe = np.where(np.isfinite(m), m, 0.0)
    out = np.log(np.sum(np.exp(a - m_safe), axis=axis, keepdims=True)) + m_safe
    rows: FloatArray = np.squeeze(out, axis=axis)
    return rows


def normalize_log_weights(log_w: FloatArray) -> FloatArray:
    """Log weights shifted so that ``Σ exp = 1``."""
    total = logsumexp_rows(log_w)
    if not np.isfinite(total):
        msg = "kernel weights sum to zero (or are not finite)"
        raise DensityError(msg)
    return log_w - total


def segment_logsumexp(values: FloatArray, starts: np.ndarray, n_segments: int) -> FloatArray:
    """Log-sum-exp of consecutive segments of ``values`` beginning at ``starts`` (non-empty)."""
    m = np.maximum.reduceat(values, starts)
    seg = np.repeat(np.arange(n_segments), np.diff(np.append(starts, len(values))))
    s = np.bincount(seg, weights=np.exp(values - m[seg]), minlength=n_segments)
    return np.log(s) + m


@dataclass(frozen=True)
class ProductKDE:
    """``P(x) = Σ_k w_k Π_b K_b(x_b | μ_kb)`` with ``Σ w_k = 1``; see the module docstring.

    ``blocks``: the factors, each with ``K`` centres. ``log_weights``: ``(K,)`` (normalised
    on construction; default uniform). ``cutoff``: neighbour-search radius in σ of block 0.
    """

    blocks: tuple[Block, ...]
    #: None on construction means uniform; always an array after it.
    log_weights: FloatArray = field(default=None)  # type: ignore[arg-type]
    cutoff: float = DEFAULT_CUTOFF

    def __post_init__(self) -> None:
        if not self.blocks:
            msg = "a product KDE needs at least one block"
            raise DensityError(msg)
        sizes = {len(b.centres) for b in self.blocks}
        if len(sizes) != 1 or 0 in sizes:
            msg = f"every block needs the same non-zero number of kernels, got {sorted(sizes)}"
            raise DensityError(msg)
        k = sizes.pop()
        if self.log_weights is None:
            log_w = np.full(k, -np.log(k))
        else:
            log_w = np.asarray(self.log_weights, dtype=np.float64)
            if log_w.shape != (k,) or np.any(np.isnan(log_w)):
                msg = f"log_weights must be ({k},) without NaN, got shape {log_w.shape}"
                raise DensityError(msg)
            log_w = normalize_log_weights(log_w)
        object.__setattr__(self, "log_weights", log_w)
        if not self.cutoff > 0.0:
            msg = f"cutoff must be > 0, got {self.cutoff!r}"
            raise DensityError(msg)

    @classmethod
    def from_weights(
        cls, blocks: tuple[Block, ...], weights: ArrayLike, cutoff: float = DEFAULT_CUTOFF
    ) -> ProductKDE:
        """Build from linear weights ``(K,)`` (≥ 0, not all zero; normalised here)."""
        w = np.asarray(weights, dtype=np.float64)
        if np.any(w < 0.0) or not np.any(w > 0.0):
            msg = "kernel weights must be >= 0 and not all zero"
            raise DensityError(msg)
        with np.errstate(divide="ignore"):
            return cls(blocks, np.log(w), cutoff)

    def __len__(self) -> int:
        return len(self.log_weights)

    @cached_property
    def _tree(self) -> cKDTree:
        first = self.blocks[0]
        if not isinstance(first, GaussianBlock):
            msg = "the neighbour search needs a Gaussian first block"
            raise DensityError(msg)
        return cKDTree(first.centres / first.sigma)

    def _check(self, queries: tuple[ArrayLike, ...]) -> tuple[FloatArray, ...]:
        if len(queries) != len(self.blocks):
            msg = f"query needs {len(self.blocks)} arrays (one per block), got {len(queries)}"
            raise DensityError(msg)
        checked = tuple(b.check_query(x) for b, x in zip(self.blocks, queries, strict=True))
        if len({len(x) for x in checked}) != 1:
            msg = "every query array needs the same number of rows"
            raise DensityError(msg)
        return checked

    def log_kernel_matrix(self, *queries: ArrayLike) -> FloatArray:
        """``(Q, K)`` log of ``w_k K(x_q | μ_k)`` for every query and kernel."""
        xs = self._check(queries)
        out = np.broadcast_to(self.log_weights, (len(xs[0]), len(self))).copy()
        for b, x in zip(self.blocks, xs, strict=True):
            out += b.log_kernel_matrix(x)
        return out

    def log_density(self, *queries: ArrayLike, neighbours: bool | None = None) -> FloatArray:
        """``(Q,)`` log densities; ``neighbours`` forces (True) or forbids (False) the KD-tree.

        By default the tree is used when there are more than ``DENSE_MAX_KERNELS`` kernels
        and the first block is Gaussian.
        """
        xs = self._check(queries)
        n_q = len(xs[0])
        if n_q == 0:
            return np.zeros(0)
        use_tree = (
            (len(self) > DENSE_MAX_KERNELS and isinstance(self.blocks[0], GaussianBlock))
            if neighbours is None
            else neighbours
        )
        if not use_tree:
            chunk = max(1, DENSE_CHUNK_PAIRS // len(self))
            return np.concatenate(
                [
                    logsumexp_rows(self.log_kernel_matrix(*(x[i : i + chunk] for x in xs)))
                    for i in range(0, n_q, chunk)
                ]
            )
        first = self.blocks[0]
        assert isinstance(first, GaussianBlock)  # the tree is only used then
        scaled = xs[0] / first.sigma
        return self._sum_pairs(xs, cKDTree(scaled), scaled)

    def log_density_at_kernels(self) -> FloatArray:
        """``(K,)`` log density at every kernel's own centre, with the kernels' own tree as
        the query tree. On the KD-tree path these are exactly :meth:`log_density`'s values
        for the queries the centres were made of (a quaternion block's centres are the
        normalised inputs, not normalised again); on the dense path equal to rounding."""
        first = self.blocks[0]
        if len(self) <= DENSE_MAX_KERNELS or not isinstance(first, GaussianBlock):
            return self.log_density(*(b.centres for b in self.blocks))
        scaled = first.centres / first.sigma
        return self._sum_pairs(tuple(b.centres for b in self.blocks), self._tree, scaled)

    def _sum_pairs(
        self, xs: tuple[FloatArray, ...], query_tree: cKDTree, scaled: FloatArray
    ) -> FloatArray:
        """Log-sum over the kernels within ``cutoff`` of each query (the nearest one for a
        query with none)."""
        n_q = len(xs[0])
        pairs = query_tree.sparse_distance_matrix(self._tree, self.cutoff, output_type="ndarray")
        qi = pairs["i"].astype(np.int64)
        ki = pairs["j"].astype(np.int64)
        empty = np.flatnonzero(np.bincount(qi, minlength=n_q) == 0)
        if empty.size:
            _, nearest = self._tree.query(scaled[empty], k=1)
            qi = np.concatenate([qi, empty])
            ki = np.concatenate([ki, np.atleast_1d(nearest).astype(np.int64)])
        # A stable sort by query; on 16-bit keys numpy's stable sort is a radix sort (the
        # same order, several times faster).
        keys = qi.astype(np.int16) if n_q <= np.iinfo(np.int16).max else qi
        order = np.argsort(keys, kind="stable")
        qi, ki = qi[order], ki[order]
        counts = np.bincount(qi, minlength=n_q)
        values = self.log_weights[ki]
        for b, x in zip(self.blocks, xs, strict=True):
            values += b.log_kernel_pairs(x, qi, ki)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        return segment_logsumexp(values, starts, n_q)

    def sample(self, n: int, rng: RngLike = None) -> tuple[tuple[FloatArray, ...], np.ndarray]:
        """``n`` samples: (one ``(n, d_b)`` array per block, the ``(n,)`` kernel indices)."""
        gen = as_generator(rng)
        index = gen.choice(len(self), size=n, p=np.exp(self.log_weights))
        return tuple(b.sample(index, gen) for b in self.blocks), index
