"""``pioneer-push demo``, short: one push of the cylinder through the whole chain over DDS."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("rclpy")

from pioneer_push_predictor.cli import main
from pioneer_push_predictor.commands import demo as demo_command
from pioneer_push_predictor.evaluation.push_outcome import (
    NAMED_ACTIONS,
    PushOutcome,
    errors_of,
    outcome_table,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_demo_runs_one_push_and_writes_a_picture(tmp_path, capsys, small_model_file):
    out = tmp_path / "demo"
    code = main([
        "demo", "--model", str(small_model_file), "--objects", "cylinder",
        "--actions", "straight", "--out", str(out), "--json",
    ])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    summary = json.loads(captured.out)
    assert summary == json.loads((out / "summary.json").read_text())
    (push,) = summary["pushes"]
    assert push["object"] == "cylinder" and push["link"] in ("front", "side")
    assert len(push["predictions"]) == 10
    for key in ("d_lin", "d_ang", "d_norm"):
        assert push["ours"][key] >= 0.0 and push["base"][key] >= 0.0
    # The push really happened: the cylinder moved, and the prediction is in its vicinity.
    moved = (
        sum((a - b) ** 2 for a, b in zip(push["truth"][:2], push["initial"][:2], strict=True))
        ** 0.5
    )
    assert moved > 0.02
    assert push["ours"]["d_lin"] < 0.3
    picture = out / "push_01_cylinder_straight.png"
    assert push["picture"] == str(picture)
    assert picture.read_bytes()[:8] == PNG_MAGIC
    assert "executing the push" in captured.err  # progress goes to stderr with --json
    assert "mean d_norm" in outcome_table([PushOutcome(**p) for p in summary["pushes"]])


def test_pose_errors_of_one_push_are_the_metrics():
    identity = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    turned = [0.4, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]  # 180° about z, 0.4 m away
    errors = errors_of(turned, identity)
    assert errors["d_lin"] == pytest.approx(0.4)
    assert errors["d_ang"] == pytest.approx(1.0)
    assert errors["d_norm"] == pytest.approx(0.5 + 0.5)


def test_the_command_offers_the_named_pushes():
    from pioneer_push_predictor.ros.demo import DemoSettings

    assert demo_command.ACTION_CHOICES == tuple(NAMED_ACTIONS)
    assert DemoSettings.__dataclass_fields__["actions"].default == demo_command.DEFAULT_ACTIONS


def test_demo_without_a_model_says_what_to_do(tmp_path, capsys):
    code = main(["demo", "--model", str(tmp_path / "none.npz"), "--out", str(tmp_path)])
    assert code == 2
    assert "no model at" in capsys.readouterr().err


def test_demo_pushes_an_untrained_action_with_the_shipped_model(tmp_path, capsys):
    """The shipped model's action-conditioned models answer a push of no trained action."""
    out = tmp_path / "demo"
    code = main(["demo", "--objects", "cuboid", "--actions", "0.15:7:3", "--out", str(out),
                 "--json"])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    (push,) = json.loads(captured.out)["pushes"]
    assert push["action"] == "0.15:7:3" and len(push["predictions"]) == 10
    assert push["ours"]["d_lin"] < 0.3
    assert (out / "push_01_cuboid_0.15_7_3.png").read_bytes()[:8] == PNG_MAGIC


def test_demo_refuses_a_push_it_cannot_read(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["demo", "--actions", "0.15:7", "--out", str(tmp_path)])
    assert "a push is straight, left, right or V:W_DEG:T" in capsys.readouterr().err


def _children_running(text: str) -> list[int]:
    """Pids of this process's children whose command line holds ``text``."""
    import os
    from pathlib import Path

    pids = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            stat = (proc / "stat").read_text()
            cmdline = (proc / "cmdline").read_bytes()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if ppid == os.getpid() and text.encode() in cmdline:
            pids.append(int(proc.name))
    return pids


def test_demo_runs_a_push_again_when_the_driver_stalls(tmp_path, capsys, small_model_file):
    """A real stall: the driver process is stopped (SIGSTOP) for 1 s as soon as the robot
    is commanded to move, so push_executor's watchdog stops the push; the demo runs it
    again from a fresh reset and scores it."""
    import os
    import signal
    import threading
    import time

    import rclpy
    from geometry_msgs.msg import Twist

    stalled = threading.Event()
    done = threading.Event()

    def stall_once() -> None:
        context = rclpy.Context()
        context.init(args=["--ros-args"])
        node = rclpy.create_node("stall_the_driver", context=context)
        moving = threading.Event()
        node.create_subscription(
            Twist, "cmd_vel", lambda m: moving.set() if m.linear.x != 0.0 else None, 10
        )
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        try:
            while not done.is_set() and not moving.is_set():
                executor.spin_once(timeout_sec=0.05)
            drivers = _children_running("ros.fake_pioneer_driver import main")
            if moving.is_set() and drivers:
                for pid in drivers:
                    os.kill(pid, signal.SIGSTOP)
                time.sleep(1.0)
                for pid in drivers:
                    os.kill(pid, signal.SIGCONT)
                stalled.set()
        finally:
            executor.shutdown()
            node.destroy_node()
            context.try_shutdown()

    staller = threading.Thread(target=stall_once)
    staller.start()
    try:
        code = main([
            "demo", "--model", str(small_model_file), "--objects", "cuboid",
            "--actions", "straight", "--out", str(tmp_path / "demo"), "--json",
        ])  # fmt: skip
    finally:
        done.set()
        staller.join()
    captured = capsys.readouterr()
    assert stalled.is_set()
    assert code == 0, captured.err
    assert "odom silent" in captured.err and "running this push again" in captured.err
    (push,) = json.loads(captured.out)["pushes"]
    # The push ran again and was scored: the object moved, ten predictions were compared.
    moved = np.hypot(push["truth"][0] - push["initial"][0], push["truth"][1] - push["initial"][1])
    assert moved > 0.02 and len(push["predictions"]) == 10
    assert push["ours"]["d_lin"] >= 0.0 and push["base"]["d_lin"] >= 0.0
