"""What every benchmark's JSON report shares: the machine it ran on, millisecond
statistics, and writing the report.

The benchmarks are run as scripts (``python bench/bench_X.py``), so this file sits beside
them on ``sys.path``.
"""

from __future__ import annotations

import json
import os
import platform
from pathlib import Path
from typing import Any

import numpy as np


def machine(**load: Any) -> dict:
    """The Python version, the cores visible and ``load``: the load averages the benchmark
    took (keyword → value), e.g. ``load_average_1min=[start, end]``."""
    return {"python": platform.python_version(), "cores_visible": os.cpu_count(), **load}


def ms_stats(seconds: Any) -> dict:
    """Median, 90th percentile, minimum, maximum and count of ``seconds``, in ms."""
    a = np.asarray(seconds, dtype=np.float64) * 1000.0
    return {"p50": float(np.percentile(a, 50)), "p90": float(np.percentile(a, 90)),
            "min": float(a.min()), "max": float(a.max()), "n": len(a)}  # fmt: skip


def write_report(path: Path, report: dict, name: str) -> None:
    """Write ``report`` as indented JSON to ``path`` (folders made) and say so."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(f"{name}: wrote {path}")
