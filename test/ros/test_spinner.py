"""Stopping the package's spinner (``ros/spin.py``, used by ``replay --with-driver`` and the
chain client): no callback may meet a destroyed entity.

With rclpy's multi-threaded executor, ``shutdown()`` returns while pool threads may still be
running callbacks (and destroys its guard condition under them); rclpy then prints "The
following exception was never retrieved: cannot use Destroyable because destruction was
requested" — the stray line ``replay --with-driver`` printed. With two 1 kHz timers,
``scripts/check_executor_stop.py multi --runs 100`` showed it in 19 of 100 runs; the
single-threaded spinner used instead must show it in none.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

REPO = Path(__file__).resolve().parents[2]
RUNS = 30

SCRIPT = f"""
import gc, time
import rclpy
from pioneer_push_predictor.ros.spin import Spinner
for i in range({RUNS}):
    context = rclpy.Context()
    rclpy.init(context=context)
    busy = rclpy.create_node(f"busy_{{i}}", context=context)
    busy.create_timer(0.001, lambda: time.sleep(0.002))
    other = rclpy.create_node(f"other_{{i}}", context=context)
    other.create_timer(0.001, lambda: None)
    spinners = [Spinner(context, [busy]), Spinner(context, [other])]
    time.sleep(0.1)
    for spinner in spinners:
        spinner.stop()
    busy.destroy_node()
    other.destroy_node()
    rclpy.try_shutdown(context=context)
    del spinners, spinner
    gc.collect()
print("done")
"""


def test_stopping_the_spinner_leaves_no_callback_behind():
    env = dict(os.environ, PYTHONPATH=str(REPO))
    result = subprocess.run(
        [sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "done"
    assert "never retrieved" not in result.stderr, result.stderr
    assert "Traceback" not in result.stderr, result.stderr
