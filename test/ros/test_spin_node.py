"""``spin_node`` stops cleanly: a signal while a callback runs lets it finish, no traceback.

Each node executable runs through ``spin_node``. On SIGINT/SIGTERM it waits for the
callbacks still running before the executor's shutdown and the node's destruction; the
wait must work on rclpy's own task objects (it once handed them to
``concurrent.futures.wait`` and every node stopping under load printed an
``AttributeError`` traceback).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

REPO = Path(__file__).resolve().parents[2]

SCRIPT = """
import sys, time
from pathlib import Path
from rclpy.node import Node
from pioneer_push_predictor.ros.spin import spin_node

marker = Path(sys.argv[1])

class Slow(Node):
    def __init__(self):
        super().__init__("spin_node_test_slow")
        self.create_timer(0.05, self._tick)

    def _tick(self):
        marker.write_text("running")
        time.sleep(1.0)  # the signal arrives in here
        marker.write_text("finished")

spin_node(Slow, ["--ros-args"], threads=2)
print("stopped", flush=True)
"""


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_during_a_callback_lets_it_finish(tmp_path, signum):
    marker = tmp_path / "marker"
    env = dict(os.environ, PYTHONPATH=str(REPO), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    process = subprocess.Popen(
        [sys.executable, "-c", SCRIPT, str(marker)], env=env, text=True,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60.0
        while not (marker.is_file() and marker.read_text() == "running"):
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, "the node's timer never ran"
            time.sleep(0.01)
        process.send_signal(signum)
        out, err = process.communicate(timeout=30.0)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == 0, err
    assert "stopped" in out
    assert "Traceback" not in err and "never retrieved" not in err, err
    # The callback that was running when the signal came finished before the node went.
    assert marker.read_text() == "finished"
