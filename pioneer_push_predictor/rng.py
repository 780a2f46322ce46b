"""One way to say "random": every random function takes ``rng: RngLike``."""

from __future__ import annotations

import zlib

import numpy as np

#: A seed, a generator, or None (fresh entropy). Normalise once with :func:`as_generator`.
RngLike = np.random.Generator | int | np.integer | None


def as_generator(rng: RngLike) -> np.random.Generator:
    """The :class:`numpy.random.Generator` for ``rng`` (the same object if it is one)."""
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or isinstance(rng, (int, np.integer)):
        return np.random.default_rng(rng)
    msg = f"rng must be a numpy Generator, an int seed or None, got {type(rng).__name__}"
    raise TypeError(msg)


def name_seed(name: str) -> int:
    """A seed word for ``name`` (CRC-32 of its UTF-8 bytes): the same on every machine and
    run, so a seed built from names does not depend on where the name stands in a list."""
    return zlib.crc32(name.encode("utf-8"))
