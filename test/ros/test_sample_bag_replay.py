"""The shipped bags over real DDS: replay reaches a running subscriber; replay with the
fake driver re-simulates the push and prints the comparison."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import Twist  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402

from pioneer_push_predictor.bags import BagReader  # noqa: E402
from pioneer_push_predictor.ros.player import ros_messages  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
BAGS = REPO / "bags"
#: Generous: a run takes ≈ 15 s alone, more on a loaded 2-core machine.
EXIT_TIMEOUT_S = 180.0
#: Re-simulated final poses within this of the recorded ones (m): the same world, the
#: same commands; measured 0.6–3 mm at rate 1.
RESIM_TOLERANCE_M = 0.01


def _cli(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run(
        [sys.executable, "-m", "pioneer_push_predictor.cli", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=EXIT_TIMEOUT_S,
    )


def test_replaying_a_shipped_bag_delivers_every_cmd_vel(ros):
    bag = BAGS / "cuboid_front_push"
    with BagReader(bag) as reader:
        expected = [
            (m.linear.x, m.angular.z) for _t, _topic, m in ros_messages(reader, ["/cmd_vel"])
        ]
    node = ros.add(rclpy.create_node("cmd_vel_listener", context=ros.context))
    got: list[tuple[float, float]] = []
    lock = threading.Lock()

    def on_twist(msg: Twist) -> None:
        with lock:
            got.append((msg.linear.x, msg.angular.z))

    node.create_subscription(Twist, "/cmd_vel", on_twist, QoSProfile(depth=100))
    result = _cli("replay", str(bag), "--rate", "4", "--wait", "3", "--json")
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout.strip().splitlines()[-1])
    assert summary["published"]["/cmd_vel"] == len(expected) == 41
    deadline = time.monotonic() + 5.0
    while len(got) < len(expected) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert got == expected


def test_replay_with_driver_prints_the_comparison():
    result = _cli(
        "replay", str(BAGS / "cuboid_front_push"), "--with-driver", "--predictor-timeout", "0.5",
        "--json",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "never retrieved" not in result.stderr and "Destroyable" not in result.stderr
    out = result.stdout
    for row in ("object final recorded", "re-simulated", "predicted", "robot re-simulated"):
        assert row in out
    assert "predictor unavailable: no /predict_push service" in out
    report = json.loads(out.strip().splitlines()[-1])
    assert report["recorded_source"] == "ground truth" and report["link"] == "front"
    assert report["predicted"] is None
    # The push moved the cuboid ~0.39 m; the re-simulation lands within a centimetre.
    moved = report["recorded"][0] - report["object_start"][0]
    assert moved > 0.3
    assert report["errors"]["resimulated"]["d_lin"] < RESIM_TOLERANCE_M
    assert report["errors"]["robot"]["d_lin"] < RESIM_TOLERANCE_M


def test_replay_with_driver_errors_are_one_clear_line(tmp_path):
    result = _cli("replay", str(BAGS / "cuboid_front_push"), "--with-driver", "--push", "3")
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    assert "has 1 push(es); push 3 is not one" in result.stderr
    result = _cli("replay", str(BAGS / "cuboid_front_push"), "--with-driver", "--loop")
    assert result.returncode == 2 and "does not take --loop" in result.stderr
    result = _cli(
        "replay", str(BAGS / "cuboid_front_push"), "--with-driver", "--object", "no_such_thing"
    )
    assert result.returncode == 1 and "cannot use object no_such_thing" in result.stderr


#: What rclpy prints when an executor's callback meets an entity destroyed under it.
STRAY = ("never retrieved", "Destroyable")
#: Re-simulated vs recorded for the stamped bag (m). Commands reach the driver with the
#: machine's scheduling jitter: one 0.1 s command period is 10 mm at 0.1 m/s; measured 1–12 mm
#: at load 12 on 2 cores, for the Twist and the TwistStamped bag alike. A driver ignoring the
#: stamped commands would leave the cuboid 0.39 m short.
STAMPED_TOLERANCE_M = 0.02


def _jazzy_robot_bag(src: Path, out: Path) -> Path:
    """``src`` as a Jazzy robot would have recorded it: ``cmd_vel`` as ``TwistStamped``
    (stamped at receive time) and odometry on ``/pose`` (p2os, RosAria port)."""
    from pioneer_push_predictor.bags import BagWriter, Compression, Storage

    with BagReader(src) as reader:
        store = reader.typestore()
        names = {"/odom": "/pose"}
        with BagWriter(out, Storage.MCAP, Compression.ZSTD, typestore=store) as writer:
            for t in reader.info.topics:
                msgtype = "geometry_msgs/msg/TwistStamped" if t.name == "/cmd_vel" else t.msgtype
                writer.add_topic(names.get(t.name, t.name), msgtype, t.offered_qos)
            for m in reader.messages():
                data = m.data
                if m.topic == "/cmd_vel":
                    t = store.types
                    stamp = t["builtin_interfaces/msg/Time"](
                        sec=m.timestamp_ns // 10**9, nanosec=m.timestamp_ns % 10**9
                    )
                    stamped = t["geometry_msgs/msg/TwistStamped"](
                        header=t["std_msgs/msg/Header"](stamp=stamp, frame_id="base_link"),
                        twist=reader.decode(m),
                    )
                    data = store.serialize_cdr(stamped, "geometry_msgs/msg/TwistStamped")
                writer.write(names.get(m.topic, m.topic), m.timestamp_ns, data)
    return out


def test_replay_with_driver_of_stamped_commands_and_odometry_on_pose(tmp_path):
    bag = _jazzy_robot_bag(BAGS / "cuboid_front_push", tmp_path / "jazzy_robot")
    result = _cli(
        "replay", str(bag), "--with-driver", "--odom-topic", "/pose", "--predictor-timeout", "0",
        "--json",
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert not any(s in result.stderr for s in STRAY), result.stderr
    report = json.loads(result.stdout.strip().splitlines()[-1])
    assert report["recorded"][0] - report["object_start"][0] > 0.3  # the cuboid was pushed
    assert report["errors"]["resimulated"]["d_lin"] < STAMPED_TOLERANCE_M
    assert report["errors"]["robot"]["d_lin"] < STAMPED_TOLERANCE_M
    # Without --odom-topic: one line naming the odometry topic the bag has.
    result = _cli("replay", str(bag), "--with-driver", "--predictor-timeout", "0")
    assert result.returncode == 1
    assert "the bag has no /odom; it has /pose: choose that as the odometry topic" in result.stderr
    assert "Traceback" not in result.stderr
