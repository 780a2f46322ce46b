"""``pioneer-push bringup`` as a user runs it: a subprocess, an object file, Ctrl-C."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")

from pioneer_push_predictor.geometry import make_pose, quat_from_yaw  # noqa: E402
from pioneer_push_predictor.ros.client import (  # noqa: E402
    ChainClient,
    Service,
    predict_request,
)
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
    client = ChainClient(ros.context, name="bringup_test", timeout=TIMEOUT_S)
    try:
        assert client.wait_for_server(Service.RESET), "no driver"
        assert client.wait_for_server(Service.PREDICT), "no predictor"
        children = _children(bringup.pid)
        assert len(children) == 4, children  # driver, point cloud, predictor, executor
        # A second chain in this ROS domain (another test run whose ROS_DOMAIN_ID came out
        # the same) would answer our requests about its own object.
        # Node names are discovered separately from services (and may lag behind them).
        wanted = ("fake_pioneer_driver", "predictor_node")
        end = time.monotonic() + TIMEOUT_S
        while True:
            nodes = [name for name, _ns in client.node.get_node_names_and_namespaces()]
            if all(name in nodes for name in wanted) or time.monotonic() > end:
                break
            time.sleep(0.2)
        for name in wanted:
            assert nodes.count(name) == 1, f"another node chain shares this domain: {nodes}"

        object_pose = make_pose([1.2, -0.1, 0.0], quat_from_yaw(0.5))
        reset = client.reset(
            str(object_file),
            object_pose,
            viewing_pose(object_pose, heading=0.0),
            friction=0.25,
            seed=1,
        )
        assert "flat_box" in reset.message
        # The driver shoots periodically (camera_rate 1 Hz): a shot taken after this moment
        # is of the new world. (One taken between the request and the reset shows the old
        # world, and the odometry interpolated across the robot's jump puts it elsewhere.)
        after_reset = client.now()
        push = predict_request((0.1, 0.0), 4.0, num_env_contacts=3)
        response = client.predict(push, after=after_reset)  # asks until it has the new shot
        assert len(response.predicted_object_poses) == 10
        estimate = response.object_pose
        assert abs(estimate[0] - 1.2) < 0.12 and abs(estimate[1] + 0.1) < 0.12, estimate
    finally:
        bringup.send_signal(signal.SIGINT)
        code = bringup.wait(timeout=30.0)
        log.close()
        client.close()
    output = (tmp_path / "bringup.log").read_text()
    assert code == 0, output
    assert "all nodes stopped" in output
    assert not [pid for pid in children if _alive(pid)], "orphaned node processes"
