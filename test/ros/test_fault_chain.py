"""Faults in the running chain, over real DDS: a node killed and restarted, a driver killed.

- ``pointcloud_node`` killed (SIGKILL) while the chain runs: ``/predict_push`` answers
  ``STALE_OBJECT`` once the last object is older than ``stale_after``, and ``OK`` again once
  a restarted ``pointcloud_node`` delivers features, without restarting the predictor.
- The driver killed in the middle of a push: ``push_executor`` stops (zero twist on
  ``cmd_vel``), answers ``ODOM_SILENT`` saying what happened; ``pioneer-push demo`` whose
  driver dies mid-push says so and exits non-zero.

The nodes that are killed run as their own processes (as ``pioneer-push bringup`` starts
them); the others run in this process.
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

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import Twist  # noqa: E402
from pioneer_push_predictor_interfaces.action import ExecutePush  # noqa: E402
from pioneer_push_predictor_interfaces.srv import PredictPush  # noqa: E402
from rclpy.action import ActionClient  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from pioneer_push_predictor.config import config_files, shipped_model_path  # noqa: E402
from pioneer_push_predictor.ros import conversions as conv  # noqa: E402
from pioneer_push_predictor.ros.predictor_node import PredictorNode  # noqa: E402
from pioneer_push_predictor.ros.processes import node_command  # noqa: E402
from pioneer_push_predictor.ros.push_executor import PushExecutor  # noqa: E402
from pioneer_push_predictor.soak import children_of, command_line  # noqa: E402

#: Longest wait for a node process to come up and deliver (s; a loaded machine is slow).
STARTUP_S = 90.0
CALL_TIMEOUT_S = 60.0
STALE_AFTER_S = 4.0
R = PredictPush.Response


class NodeProcess:
    """One node of the chain as its own process, with the shipped configuration."""

    def __init__(self, module: str, **params: str) -> None:
        name = module.rsplit(".", 1)[-1]
        extra = [a for k, v in params.items() for a in ("-p", f"{name}:{k}:={v}")]
        self.process = subprocess.Popen(
            node_command(f"pioneer_push_predictor.ros.{module}", config_files(), extra),
            start_new_session=True,
        )

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGKILL)
        self.process.wait(timeout=10.0)

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                self.kill()


@pytest.fixture
def processes():
    started: list[NodeProcess] = []

    def start(module: str, **params: str) -> NodeProcess:
        started.append(NodeProcess(module, **params))
        return started[-1]

    yield start
    for p in started:
        p.stop()


def _wait(future, timeout: float = CALL_TIMEOUT_S):
    done = threading.Event()
    future.add_done_callback(lambda _f: done.set())
    assert done.wait(timeout), "no answer over DDS"
    return future.result()


def _until(call, accept, timeout: float, what: str):
    """Call ``call()`` until ``accept(answer)``; the last answer (fails after ``timeout``)."""
    deadline = time.monotonic() + timeout
    while True:
        answer = call()
        if accept(answer):
            return answer
        assert time.monotonic() < deadline, f"timed out waiting for {what}: last {answer}"
        time.sleep(0.2)


@pytest.mark.slow
def test_pointcloud_node_killed_and_restarted(ros, processes):
    processes("fake_pioneer_driver", camera_rate="1.0")
    overrides = [Parameter("model_path", value=str(shipped_model_path())),
                 Parameter("stale_after", value=STALE_AFTER_S)]  # fmt: skip
    predictor = ros.add(PredictorNode(context=ros.context, parameter_overrides=overrides))
    node = ros.add(rclpy.create_node("fault_chain_client", context=ros.context))
    client = node.create_client(PredictPush, "predict_push")
    assert client.wait_for_service(timeout_sec=CALL_TIMEOUT_S)
    request = PredictPush.Request(duration=4.0, num_env_contacts=0, num_predictions=1)
    request.action.linear.x = 0.1

    def predict() -> PredictPush.Response:
        return _wait(client.call_async(request))

    first = predict()
    assert first.status == R.NO_OBJECT and not first.success, first.message
    assert "no object" in first.message

    cloud = processes("pointcloud_node")
    ok = _until(predict, lambda r: r.status == R.OK, STARTUP_S, "a first answer")
    assert ok.success and len(ok.predicted_object_poses.poses) == 1
    received = predictor.features_received

    cloud.kill()
    killed = time.monotonic()
    stale = _until(predict, lambda r: r.status != R.OK, STALE_AFTER_S + 10.0, "STALE_OBJECT")
    assert stale.status == R.STALE_OBJECT and not stale.success, stale.message
    assert "stale_after" in stale.message and "pointcloud_node" in stale.message
    assert time.monotonic() - killed < STALE_AFTER_S + 10.0

    processes("pointcloud_node")
    back = _until(predict, lambda r: r.status == R.OK, STARTUP_S, "answers after the restart")
    assert back.success
    assert conv.time_from_msg(back.object_pose.header.stamp) > conv.time_from_msg(
        ok.object_pose.header.stamp
    )
    assert predictor.features_received > received  # the same predictor, new objects


@pytest.mark.slow
def test_driver_killed_mid_push_stops_the_executor(ros, processes):
    driver = processes("fake_pioneer_driver", camera_rate="0.0")
    executor = ros.add(PushExecutor(context=ros.context))
    node = ros.add(rclpy.create_node("fault_push_client", context=ros.context))
    commands: list[tuple[float, Twist]] = []
    node.create_subscription(
        Twist, "cmd_vel", lambda m: commands.append((time.monotonic(), m)), 10
    )
    action = ActionClient(node, ExecutePush, "execute_push")
    assert action.wait_for_server(timeout_sec=CALL_TIMEOUT_S)
    deadline = time.monotonic() + STARTUP_S
    while executor.count_publishers("odom") == 0 or not commands_subscribed(node):
        assert time.monotonic() < deadline, "the driver did not come up"
        time.sleep(0.1)
    time.sleep(1.0)  # odometry flowing

    goal = ExecutePush.Goal(duration=6.0)
    goal.twist.linear.x = 0.1
    handle = _wait(action.send_goal_async(goal))
    assert handle.accepted
    result_future = handle.get_result_async()
    time.sleep(1.5)
    driver.kill()
    killed = time.monotonic()
    result = _wait(result_future, timeout=CALL_TIMEOUT_S).result
    ended = time.monotonic()
    assert result.status == ExecutePush.Result.ODOM_SILENT and not result.success
    assert "odom silent" in result.message and "stopped" in result.message, result.message
    assert ended - killed < 5.0, "the executor noticed late"
    assert result.elapsed < 4.5, "the push went on after the driver died"
    after = [m for t, m in commands if t > killed]
    assert after and after[-1].linear.x == 0.0 and after[-1].angular.z == 0.0, "no stop sent"


def commands_subscribed(node) -> bool:
    return node.count_subscribers("cmd_vel") >= 2  # the driver (and the test's own)


@pytest.mark.slow
def test_demo_whose_driver_dies_mid_push_says_so_and_fails(tmp_path):
    if not shipped_model_path().is_file():
        pytest.skip("no shipped model")
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    demo = subprocess.Popen(
        [sys.executable, "-m", "pioneer_push_predictor.cli", "demo", "--objects", "cylinder",
         "--actions", "straight", "--out", str(tmp_path / "demo")],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env,
        start_new_session=True,
    )  # fmt: skip
    lines: list[str] = []
    killed = None
    try:
        deadline = time.monotonic() + 4 * STARTUP_S
        for line in demo.stdout:
            lines.append(line)
            if "executing the push" in line and killed is None:
                # Mid-push: the executor first resets the robot to the start pose (which
                # needs the driver; on a loaded machine more than 2 s), then logs that it
                # drives and pushes for 4 s: 1 s after that line is mid-push.
                _wait_for_line(tmp_path / "demo" / "nodes.log", "execute_push: driving")
                time.sleep(1.0)
                killed = _kill_child(demo.pid, "fake_pioneer_driver")
            assert time.monotonic() < deadline, "".join(lines)
        demo.wait(timeout=60.0)
    finally:
        if demo.poll() is None:
            os.killpg(demo.pid, signal.SIGKILL)
            demo.wait()
    text = "".join(lines)
    assert killed is not None, f"the demo never pushed:\n{text}"
    assert demo.returncode != 0, text
    assert "odom silent" in text and "fake_pioneer_driver" in text, text


def _wait_for_line(path, text: str, timeout: float = 30.0) -> None:
    """Until a line holding ``text`` is in the file at ``path`` (or ``timeout`` s)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and text in path.read_text(encoding="utf-8", errors="replace"):
            return
        time.sleep(0.05)


def _kill_child(parent: int, name: str) -> int:
    for pid in children_of(parent):
        if name in command_line(pid):
            os.kill(pid, signal.SIGKILL)
            return pid
    raise AssertionError(f"no {name} child of {parent}")


def test_helpers_find_children():
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        assert child.pid in children_of(os.getpid())
        # Right after the fork the command line is the parent's, and while the venv's
        # Python re-executes itself it reads empty: wait for the child's own.
        deadline = time.monotonic() + 20.0
        while "time.sleep(30)" not in command_line(child.pid):
            assert time.monotonic() < deadline, repr(command_line(child.pid))
            time.sleep(0.05)
    finally:
        child.kill()
        child.wait()
    assert Path("/proc").is_dir()
