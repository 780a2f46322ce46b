"""Keep a node's resident memory flat (glibc's malloc, through ctypes; pure, no ROS).

The nodes allocate and free large numpy temporaries all the time: a 640×480 camera shot is
rendered through a dozen arrays of 2–7 MB, each prediction builds its densities. glibc
serves blocks above its *mmap threshold* with ``mmap`` and gives them back on ``free``, but
it raises that threshold (up to 32 MB) every time such a block is freed, so from then on the
temporaries come from the heap and the heap stays as large as its busiest moment. Fixing
the threshold at :data:`MMAP_THRESHOLD` keeps the temporaries on ``mmap``
(``bench/bench_driver_memory.py`` measures the fake driver's resident size over resets;
docs/reliability.md has the numbers).

The predictor is the exception (:func:`keep_temporaries_on_heap`): its temporaries are of
the same few sizes on every shot, and unmapping them meant faulting their pages in again
for every new shot (``bench/bench_first_request.py`` counts the faults and the time).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools

#: Blocks at least this large are mapped and unmapped on their own (bytes).
MMAP_THRESHOLD = 1 << 20
#: mallopt parameters (glibc's malloc.h).
#: The predictor's mmap threshold: above its query densities' temporaries (a few MB), below
#: what let its resident size creep in the soak (32 MB: +56 MB after the warm-up, more than
#: the soak allows; ``test/commands/test_soak.py``).
PREDICTOR_MMAP_THRESHOLD = 8 << 20
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_M_ARENA_MAX = -8


@functools.cache
def _libc():
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.mallopt  # noqa: B018 - glibc only
        libc.malloc_trim  # noqa: B018
    except (OSError, AttributeError):
        return None
    return libc


def keep_resident_size_flat() -> bool:
    """Fix glibc's mmap threshold (and trim the heap above 2 × it); False without glibc."""
    libc = _libc()
    if libc is None:
        return False
    ok = libc.mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1
    return bool(ok and libc.mallopt(_M_TRIM_THRESHOLD, 2 * MMAP_THRESHOLD) == 1)


def release_freed_memory() -> None:
    """Give memory freed on the heap back to the system now (``malloc_trim``)."""
    libc = _libc()
    if libc is not None:
        libc.malloc_trim(0)


def keep_temporaries_on_heap() -> bool:
    """For a process whose large temporaries recur at the same sizes (the predictor): serve
    blocks below :data:`PREDICTOR_MMAP_THRESHOLD` from the heap and keep it (trim above
    2 × that) instead of mapping, unmapping and faulting in every block above 1 MB. The
    resident size then stays near the busiest moment's instead of following every
    temporary. All threads share one heap (one malloc arena): a prediction runs on whichever
    executor thread is free, and with an arena per thread each one grew to the busiest
    shot's size (the predictor's resident size crept up over a soak as more threads had
    run a prediction). False without glibc."""
    libc = _libc()
    if libc is None:
        return False
    ok = libc.mallopt(_M_ARENA_MAX, 1) == 1
    ok = ok and libc.mallopt(_M_MMAP_THRESHOLD, PREDICTOR_MMAP_THRESHOLD) == 1
    return bool(ok and libc.mallopt(_M_TRIM_THRESHOLD, 2 * PREDICTOR_MMAP_THRESHOLD) == 1)
