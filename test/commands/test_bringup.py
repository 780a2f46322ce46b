"""``pioneer-push bringup`` as a user runs it: a subprocess, an object file, Ctrl-C."""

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
from pioneer_push_predictor_interfaces.srv import PredictPush, ResetWorld  # noqa: E402

from pioneer_push_predictor.geometry import make_pose, quat_from_yaw  # noqa: E402
from pioneer_push_predictor.ros import conversions as conv  # noqa: E402
from pioneer_push_predictor.sim import viewing_pose  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
TIMEOUT_S = 60.0
#: A shape the library does not have, brought as a file (``--object FILE``).
OBJECT_YAML = """\
# A flat box the test brings along.
type: box
size: [0.16, 0.26, 0.18]
mass: 0.6
"""


def _children(pid: int) -> list[int]:
    """Process ids whose parent is ``pid`` (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def _call(client, request):
    done = threading.Event()
    future = client.call_async(request)
    future.add_done_callback(lambda _f: done.set())
    assert done.wait(TIMEOUT_S), f"no answer from {client.srv_name}"
    return future.result()


def test_bringup_serves_a_push_on_a_brought_object_and_stops_on_sigint(
    ros, tmp_path, small_model_file
):
    object_file = tmp_path / "flat_box.yaml"
    object_file.write_text(OBJECT_YAML)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO), *sys.path])}
    log = (tmp_path / "bringup.log").open("w")
    bringup = subprocess.Popen(
        [sys.executable, "-m", "pioneer_push_predictor.cli", "bringup",
         "--model", str(small_model_file)],
        env=env, stdout=log, stderr=subprocess.STDOUT, cwd=tmp_path,
    )  # fmt: skip
    try:
        node = ros.add(rclpy.create_node("bringup_test", context=ros.context))
        reset = node.create_client(ResetWorld, "fake_pioneer/reset")
        predict = node.create_client(PredictPush, "predict_push")
        assert reset.wait_for_service(timeout_sec=TIMEOUT_S), "no driver"
        assert predict.wait_for_service(timeout_sec=TIMEOUT_S), "no predictor"
        children = _children(bringup.pid)
        assert len(children) == 4, children  # driver, point cloud, predictor, executor

        object_pose = make_pose([1.2, -0.1, 0.0], quat_from_yaw(0.5))
        request = ResetWorld.Request(object=str(object_file), friction=0.25, seed=1)
        request.object_pose = conv.pose_to_msg(object_pose)
        request.robot_pose = conv.pose_to_msg(viewing_pose(object_pose, heading=0.0))
        before = node.get_clock().now().nanoseconds * 1e-9
        answer = _call(reset, request)
        assert answer.success, answer.message
        assert "flat_box" in answer.message

        push = PredictPush.Request(duration=4.0, num_env_contacts=3)
        push.action.linear.x = 0.1
        deadline = time.monotonic() + TIMEOUT_S
        while True:  # until the predictor has the object of this reset
            response = _call(predict, push)
            if (
                response.success
                and conv.time_from_msg(response.object_pose.header.stamp) >= before
            ):
                break
            assert time.monotonic() < deadline, response.message
            time.sleep(0.2)
        assert len(response.predicted_object_poses.poses) == 10
        estimate = conv.pose_from_msg(response.object_pose.pose)
        assert abs(estimate[0] - 1.2) < 0.12 and abs(estimate[1] + 0.1) < 0.12
    finally:
        bringup.send_signal(signal.SIGINT)
        code = bringup.wait(timeout=30.0)
        log.close()
    output = (tmp_path / "bringup.log").read_text()
    assert code == 0, output
    assert "all nodes stopped" in output
    assert not [pid for pid in children if _alive(pid)], "orphaned node processes"
