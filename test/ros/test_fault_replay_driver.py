"""``pioneer-push replay --with-driver`` whose fake driver is killed mid-push, over real DDS.

The replay starts ``fake_pioneer_driver`` as a process of its own (as ``pioneer-push
bringup`` does); killed (SIGKILL) while the push's ``cmd_vel`` is being replayed, the replay
stops the robot (one zero twist on ``/cmd_vel``, then no further command, as a listener in
this process sees), says which node died and how far the push had come, and exits 1 — no
traceback, no wait for a timeout.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from pioneer_push_predictor.ros.processes import exit_description
from pioneer_push_predictor.ros.replay_with_driver import _parameter_text
from pioneer_push_predictor.soak import children_of, command_line

REPO = Path(__file__).resolve().parents[2]
BAG = REPO / "bags" / "cuboid_front_push"
#: Longest wait for the replay to reach the push (s; a loaded machine is slow).
STARTUP_S = 180.0
#: The replay must end this soon after the kill (s): it notices within a quarter second.
NOTICE_S = 10.0


def _driver_of(parent: int) -> int | None:
    for pid in children_of(parent):
        if "fake_pioneer_driver" in command_line(pid):
            return pid
    return None


@pytest.mark.slow
def test_replay_whose_driver_is_killed_mid_push_stops_says_so_and_fails(ros):
    import rclpy
    from geometry_msgs.msg import Twist
    from rclpy.qos import QoSProfile

    twists: list[tuple[float, float, float]] = []  # (receive time, vx, wz)
    listener = ros.add(rclpy.create_node("cmd_vel_listener", context=ros.context))
    listener.create_subscription(
        Twist, "/cmd_vel",
        lambda m: twists.append((time.monotonic(), m.linear.x, m.angular.z)),
        QoSProfile(depth=100),
    )  # fmt: skip
    env = dict(os.environ, PYTHONPATH=str(REPO), PYTHONUNBUFFERED="1")
    # Rate 0.5: the 4 s push takes 8 s of wall time, so the kill lands in its middle.
    replay = subprocess.Popen(
        [sys.executable, "-m", "pioneer_push_predictor.cli", "replay", str(BAG),
         "--with-driver", "--predictor-timeout", "0", "--rate", "0.5"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
        start_new_session=True,
    )  # fmt: skip
    lines: list[str] = []
    pushing = threading.Event()

    def read() -> None:
        assert replay.stdout is not None
        for line in replay.stdout:
            lines.append(line)
            if "replaying the push's cmd_vel" in line:
                pushing.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        assert pushing.wait(STARTUP_S), "the replay never reached the push:\n" + "".join(lines)
        driver = _driver_of(replay.pid)
        assert driver is not None, "no fake_pioneer_driver child:\n" + "".join(lines)
        time.sleep(2.0)  # mid-push
        assert replay.poll() is None, "the replay ended before the kill:\n" + "".join(lines)
        os.kill(driver, signal.SIGKILL)
        killed_at = time.monotonic()
        replay.wait(timeout=NOTICE_S + 30.0)
        took = time.monotonic() - killed_at
    finally:
        if replay.poll() is None:
            os.killpg(replay.pid, signal.SIGKILL)
            replay.wait()
        reader.join(timeout=10.0)
    text = "".join(lines)
    assert replay.returncode == 1, text
    assert took < NOTICE_S, f"the replay took {took:.1f} s to notice:\n{text}"
    assert "fake_pioneer_driver exited (signal 9)" in text, text
    assert "push 0 stopped after" in text, text
    assert "a zero twist sent on /cmd_vel, no further command" in text, text
    assert "Traceback" not in text and "object final recorded" not in text, text
    # The robot was driven before the kill and stopped after it: one zero twist, the last
    # command (a command in flight at the kill may be taken in after it by a busy process).
    time.sleep(0.5)  # the last message's delivery
    zeros = [t for t in twists if t[1] == 0.0 and t[2] == 0.0]
    assert any(t[0] < killed_at and t[1] > 0.0 for t in twists), twists
    assert len(zeros) == 1 and twists[-1] == zeros[0], (killed_at, twists[-5:])
    assert zeros[0][0] > killed_at, (killed_at, zeros)


def test_exit_descriptions_and_parameter_values():
    assert exit_description(-9) == "exited (signal 9)"
    assert exit_description(1) == "exited (code 1)"
    assert exit_description(None) == "is running"
    assert [_parameter_text(v) for v in (True, False, 0.5, 1.0, 3, "/cmd_vel")] == [
        "true", "false", "0.5", "1.0", "3", "/cmd_vel"
    ]  # fmt: skip
