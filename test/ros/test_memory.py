"""Resident memory stays flat: the fixed mmap threshold hands large freed blocks back."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from pioneer_push_predictor.ros.memory import keep_resident_size_flat, release_freed_memory

CODE = """
import numpy as np, sys
from pioneer_push_predictor.ros.memory import keep_resident_size_flat
from pioneer_push_predictor.soak import rss_bytes
import os
if sys.argv[1] == "flat":
    assert keep_resident_size_flat()
big = np.ones(4_000_000)  # 32 MB freed: glibc would now serve blocks below that from the heap
del big
keep = []
for k in range(60):
    # render-like: temporaries of 2-7 MB, freed, with small objects kept in between
    tmp = []
    for n in (921600, 307200, 614400, 921600, 307200):
        tmp.append(np.ones(n) * k)
        keep.append(np.ones(2000))
    del tmp
print(rss_bytes(os.getpid()) / 2**20)
"""


@pytest.mark.skipif(sys.platform != "linux", reason="glibc malloc")
def test_fixed_mmap_threshold_keeps_rss_down():
    env = dict(os.environ)
    env.pop("MALLOC_MMAP_THRESHOLD_", None)
    rss = {}
    for mode in ("default", "flat"):
        out = subprocess.run([sys.executable, "-c", CODE, mode], capture_output=True,
                             text=True, check=True, env=env)  # fmt: skip
        rss[mode] = float(out.stdout.strip())
    assert rss["flat"] < rss["default"] - 15.0, rss  # the temporaries (~24 MB) went back


def test_calls_are_safe_to_repeat():
    if sys.platform == "linux":
        assert keep_resident_size_flat() is True
    release_freed_memory()
