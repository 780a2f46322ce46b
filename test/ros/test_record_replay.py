"""Recording and replay over real DDS: ``pioneer-push record`` / ``replay`` and the player API."""

from __future__ import annotations

import itertools
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from damaged_bags import CATALOGUE

rclpy = pytest.importorskip("rclpy")
from mcap.reader import make_reader  # noqa: E402
from rclpy.duration import Duration  # noqa: E402
from rclpy.qos import QoSProfile, qos_profile_sensor_data  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.interfaces import QosReliability  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import String, UInt32  # noqa: E402

from pioneer_push_predictor.bags import (  # noqa: E402
    BagReader,
    BagWriter,
    Storage,
    make_typestore,
    read_info,
)
from pioneer_push_predictor.ros.player import PlayOptions, play, ros_messages  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
UINT32 = "std_msgs/msg/UInt32"
MATCH_TIMEOUT_S = 15.0
EXIT_TIMEOUT_S = 20.0
#: Allowed relative error of replayed timing (rate within a few percent).
RATE_TOLERANCE = 0.03


def _cli(*args: str, **kwargs) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen(
        [sys.executable, "-m", "pioneer_push_predictor.cli", *args],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        **kwargs,
    )


def _wait_until(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


def _finish(proc: subprocess.Popen, sig: int | None = None) -> tuple[int, str, str]:
    if sig is not None:
        proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=EXIT_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
        pytest.fail(f"process did not exit: {err}")
    return proc.returncode, out, err


def _write_numbers_bag(path: Path, n: int, step_s: float, storage=Storage.MCAP) -> Path:
    store = make_typestore()
    t0 = time.time_ns()
    with BagWriter(path, storage, typestore=store) as writer:
        writer.add_topic("/numbers", UINT32)
        for i in range(n):
            data = store.serialize_cdr(store.types[UINT32](data=i), UINT32)
            writer.write("/numbers", t0 + int(i * step_s * 1e9), data)
    return path


class Collector:
    """A subscriber node that keeps (monotonic receive time, message) per topic.

    ``sent`` keeps each message's source timestamp (s, the publisher's write time): the
    player's schedule without this process's delays in taking the messages.
    """

    def __init__(self, ros, topics: dict[str, type], qos=None) -> None:
        self.node = ros.add(rclpy.create_node("collector", context=ros.context))
        self.got: dict[str, list] = {t: [] for t in topics}
        self.sent: dict[str, list[float]] = {t: [] for t in topics}
        self._lock = threading.Lock()
        for topic, cls in topics.items():
            self.node.create_subscription(
                cls, topic, self._callback(topic), qos or QoSProfile(depth=1000)
            )

    def _callback(self, topic):
        def store(msg, info):
            with self._lock:
                self.got[topic].append((time.monotonic(), msg))
                self.sent[topic].append(info["source_timestamp"] / 1e9)

        return store


# --- record -------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("storage", "sig"),
    [("mcap", signal.SIGINT), ("sqlite3", signal.SIGINT), ("mcap", signal.SIGTERM)],
)
def test_record_keeps_every_message_when_stopped(ros, tmp_path, storage, sig):
    n = 500
    bag = tmp_path / "bag"
    # A topic of this test alone: on a shared machine another run's subscriber to /numbers
    # (same domain id by chance) once matched first, and the burst went out before the
    # recorder had subscribed ("wrote 0 messages").
    topic = f"/numbers_{os.getpid()}_{storage}_{int(sig)}"
    node = ros.add(rclpy.create_node("numbers_source", context=ros.context))
    pub = node.create_publisher(UInt32, topic, QoSProfile(depth=n))
    proc = _cli("record", "--out", str(bag), "--topics", topic, "--storage", storage)
    try:
        _wait_until(lambda: pub.get_subscription_count() > 0, MATCH_TIMEOUT_S, "the recorder")
        for i in range(n):
            pub.publish(UInt32(data=i))
        assert pub.wait_for_all_acked(Duration(seconds=10))
    finally:
        code, out, err = _finish(proc, sig)
    assert code == 0, err
    assert f"wrote {n} messages" in out

    typestore = make_typestore()
    with AnyReader([bag], default_typestore=typestore) as reader:
        got = [reader.deserialize(raw, c.msgtype).data for c, _t, raw in reader.messages()]
        (connection,) = reader.connections
    assert got == list(range(n))
    (qos,) = connection.ext.offered_qos_profiles
    assert qos.reliability == QosReliability.RELIABLE
    assert read_info(bag).storage == storage
    if storage == "mcap":
        (mcap_file,) = bag.glob("*.mcap")
        with mcap_file.open("rb") as f:
            messages = list(make_reader(f).iter_messages())
        values = [typestore.deserialize_cdr(m.data, UINT32).data for _s, _c, m in messages]
        assert values == list(range(n))


def test_record_all_discovers_late_topics_with_their_qos(ros, tmp_path):
    bag = tmp_path / "bag"
    node = ros.add(rclpy.create_node("sources", context=ros.context))
    early = node.create_publisher(UInt32, "/early", QoSProfile(depth=10))
    proc = _cli("record", "--out", str(bag), "--compression", "zstd")
    try:
        _wait_until(lambda: early.get_subscription_count() > 0, MATCH_TIMEOUT_S, "/early")
        late = node.create_publisher(String, "/late", qos_profile_sensor_data)
        _wait_until(lambda: late.get_subscription_count() > 0, MATCH_TIMEOUT_S, "/late")
        early.publish(UInt32(data=7))
        assert early.wait_for_all_acked(Duration(seconds=5))
        for _ in range(3):  # best effort: publish a few, expect at least one
            late.publish(String(data="hello"))
            time.sleep(0.1)
    finally:
        code, _out, err = _finish(proc, signal.SIGINT)
    assert code == 0, err
    info = read_info(bag)
    assert {"/early", "/late"} <= set(info.topic_names)
    assert "/rosout" not in info.topic_names
    assert info.topic("/early").count == 1
    assert info.topic("/late").count >= 1
    (late_qos,) = info.topic("/late").offered_qos
    assert late_qos.reliability == QosReliability.BEST_EFFORT


def test_record_refuses_an_existing_bag(tmp_path):
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "keep.txt").write_text("mine")
    code, _out, err = _finish(_cli("record", "--out", str(tmp_path / "bag")))
    assert code == 1
    assert "already exists; not overwriting" in err and "Traceback" not in err
    assert (tmp_path / "bag" / "keep.txt").read_text() == "mine"


# --- replay -------------------------------------------------------------------------


@pytest.mark.parametrize("rate", [1.0, 4.0])
def test_replay_timing_follows_the_rate(ros, tmp_path, rate):
    n, step_s = 41, 0.05  # a 2 s bag
    bag = _write_numbers_bag(tmp_path / "bag", n, step_s)
    collector = Collector(ros, {"/numbers": UInt32})
    player = ros.add(rclpy.create_node("player", context=ros.context))
    with BagReader(bag) as reader:
        stats = play(player, reader, PlayOptions(rate=rate, discovery_wait_s=5.0))
    assert stats.published == {"/numbers": n}
    _wait_until(lambda: len(collector.got["/numbers"]) == n, 5.0, "every message")
    times = collector.sent["/numbers"]
    assert [m.data for _t, m in collector.got["/numbers"]] == list(range(n))
    # The schedule, from the publisher's write times (not when this process got round to
    # taking them): the median span of half the bag, so that one message sent late (a
    # loaded machine) does not decide; and never faster overall.
    k = (n - 1) // 2
    spans = sorted(times[i + k] - times[i] for i in range(n - k))
    assert spans[len(spans) // 2] == pytest.approx(k * step_s / rate, rel=RATE_TOLERANCE)
    assert times[-1] - times[0] >= (n - 1) * step_s / rate * (1.0 - RATE_TOLERANCE)


def test_replay_start_offset_and_loop(ros, tmp_path):
    bag = _write_numbers_bag(tmp_path / "bag", 10, 0.01)
    collector = Collector(ros, {"/numbers": UInt32})
    player = ros.add(rclpy.create_node("player", context=ros.context))
    stop = threading.Event()
    options = PlayOptions(loop=True, start_offset_s=0.055, discovery_wait_s=5.0)

    def stop_after_three_passes():
        _wait_until(lambda: len(collector.got["/numbers"]) >= 12, 10.0, "three passes")
        stop.set()

    stopper = threading.Thread(target=stop_after_three_passes)
    stopper.start()
    with BagReader(bag) as reader:
        stats = play(player, reader, options, stop)
    stopper.join()
    values = [m.data for _t, m in collector.got["/numbers"]]
    assert values[:12] == [6, 7, 8, 9] * 3
    assert stats.loops >= 3


def test_ros_messages_gives_rclpy_messages(tmp_path):
    bag = _write_numbers_bag(tmp_path / "bag", 5, 0.01)
    with BagReader(bag) as reader:
        rows = list(ros_messages(reader))
    assert [type(m) for _t, _topic, m in rows] == [UInt32] * 5
    assert [m.data for *_x, m in rows] == list(range(5))
    assert all(b[0] > a[0] for a, b in itertools.pairwise(rows))


def test_replay_command_reaches_a_running_subscriber_and_publishes_clock(ros, tmp_path):
    n = 30
    bag = _write_numbers_bag(tmp_path / "bag", n, 0.01, Storage.SQLITE3)
    collector = Collector(ros, {"/numbers": UInt32, "/clock": Clock})
    code, out, err = _finish(_cli("replay", str(bag), "--clock", "100", "--json", "--wait", "5"))
    assert code == 0, err
    assert '"published": {"/numbers": 30}' in out
    _wait_until(lambda: len(collector.got["/numbers"]) == n, 5.0, "every message")
    assert [m.data for _t, m in collector.got["/numbers"]] == list(range(n))
    clock = [m.clock.sec * 10**9 + m.clock.nanosec for _t, m in collector.got["/clock"]]
    assert clock, "no /clock"
    assert clock == sorted(clock)
    with BagReader(bag) as reader:
        assert reader.info.start_ns <= clock[0] and clock[-1] <= reader.info.end_ns  # last message


# --- replay errors: exit code 1, one readable line, no traceback --------------------


def _damaged(tmp_path: Path) -> Path:
    bag = _write_numbers_bag(tmp_path / "damaged", 3000, 0.001)
    (data,) = bag.glob("*.mcap")
    data.write_bytes(data.read_bytes()[: data.stat().st_size // 2])
    return bag


def _unknown_type(tmp_path: Path) -> Path:
    store = make_typestore()
    path = tmp_path / "unknown"
    text = {"demo_msgs/msg/Reading": "float64 value\n"}
    with BagWriter(path, typestore=store, lookup=text.get) as writer:
        writer.add_topic("/reading", "demo_msgs/msg/Reading")
        msg = store.types["demo_msgs/msg/Reading"](value=1.0)
        writer.write("/reading", 1, store.serialize_cdr(msg, "demo_msgs/msg/Reading"))
    return path


@pytest.mark.parametrize(
    ("make", "extra", "expected"),
    [
        (_damaged, (), "cannot read bag"),
        (_unknown_type, (), "demo_msgs/msg/Reading is not installed here"),
        (lambda p: p / "missing", (), "no bag at"),
        (lambda p: _write_numbers_bag(p / "ok", 2, 0.1), ("--topics", "/nope"), "no topic /nope"),
        (
            lambda p: _write_numbers_bag(p / "ok", 2, 0.1),
            ("--rate", "0"),
            "replay rate must be > 0",
        ),
    ],
    ids=["truncated", "unknown-type", "missing", "unknown-topic", "bad-rate"],
)
def test_replay_errors_are_one_clear_line(tmp_path, make, extra, expected):
    bag = make(tmp_path)
    code, _out, err = _finish(_cli("replay", str(bag), "--wait", "0", *extra))
    assert code == 1
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("replay: ") and expected in lines[0]


# --- bags as ros2 bag writes them ---------------------------------------------------


def _with_unknown_topic(tmp_path: Path) -> Path:
    """/numbers (installed here) beside /reading (a type this machine does not have)."""
    store = make_typestore()
    path = tmp_path / "mixed"
    text = {"demo_msgs/msg/Reading": "float64 value\n"}
    t0 = time.time_ns()
    with BagWriter(path, typestore=store, lookup=text.get) as writer:
        writer.add_topic("/numbers", UINT32)
        writer.add_topic("/reading", "demo_msgs/msg/Reading")
        for i in range(20):
            ns = t0 + i * 10_000_000
            writer.write("/numbers", ns, store.serialize_cdr(store.types[UINT32](data=i), UINT32))
            msg = store.types["demo_msgs/msg/Reading"](value=float(i))
            writer.write("/reading", ns, store.serialize_cdr(msg, "demo_msgs/msg/Reading"))
    return path


def test_replay_skips_a_topic_it_cannot_publish_and_plays_the_others(ros, tmp_path):
    bag = _with_unknown_topic(tmp_path)
    collector = Collector(ros, {"/numbers": UInt32})
    code, out, err = _finish(_cli("replay", str(bag), "--json", "--wait", "5"))
    assert code == 0, err
    lines = [line for line in err.splitlines() if line.strip()]
    assert lines == [
        "replay: warning: not replaying /reading (demo_msgs/msg/Reading): message type "
        "demo_msgs/msg/Reading is not installed here (no Python module demo_msgs.msg)"
    ]
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["published"] == {"/numbers": 20}
    assert set(summary["skipped"]) == {"/reading"}
    _wait_until(lambda: len(collector.got["/numbers"]) == 20, 5.0, "every message")


def test_replay_a_single_mcap_file(ros, tmp_path):
    bag = _write_numbers_bag(tmp_path / "bag", 15, 0.01)
    (mcap,) = bag.glob("*.mcap")
    collector = Collector(ros, {"/numbers": UInt32})
    code, _out, err = _finish(_cli("replay", str(mcap), "--wait", "5"))
    assert code == 0, err
    _wait_until(lambda: len(collector.got["/numbers"]) == 15, 5.0, "every message")
    assert [m.data for _t, m in collector.got["/numbers"]] == list(range(15))


@pytest.mark.parametrize("name", list(CATALOGUE))
def test_replay_of_damaged_bags_is_one_line_and_exit_code_1(tmp_path, name):
    make, expected = CATALOGUE[name]
    code, _out, err = _finish(_cli("replay", str(make(tmp_path)), "--wait", "0"))
    assert code == 1
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("replay: ") and expected in lines[0]


def test_record_pushes_preset_with_stamped_commands_and_odometry_on_pose(ros, tmp_path):
    """A Jazzy robot: TwistStamped on /cmd_vel, odometry on /pose (p2os, RosAria port)."""
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry

    from pioneer_push_predictor.bags.pushes import PushTopics, extract_pushes

    bag = tmp_path / "bag"
    node = ros.add(rclpy.create_node("robot", context=ros.context))
    cmd = node.create_publisher(TwistStamped, "/cmd_vel", 10)
    odom = node.create_publisher(Odometry, "/pose", 10)
    other = node.create_publisher(UInt32, "/not_recorded", 10)
    proc = _cli("record", "--out", str(bag), "--pushes", "--odom-topic", "pose")
    try:
        for pub in (cmd, odom):
            _wait_until(lambda p=pub: p.get_subscription_count() > 0, MATCH_TIMEOUT_S, "record")
        odom.publish(Odometry())
        assert odom.wait_for_all_acked(Duration(seconds=5))  # recorded before the push
        time.sleep(0.1)
        for _ in range(10):
            msg = TwistStamped()
            msg.header.stamp = node.get_clock().now().to_msg()
            msg.twist.linear.x = 0.1
            cmd.publish(msg)
            time.sleep(0.1)
        cmd.publish(TwistStamped())  # stop
        other.publish(UInt32(data=1))
        for pub in (cmd, odom):
            assert pub.wait_for_all_acked(Duration(seconds=5))
    finally:
        code, _out, err = _finish(proc, signal.SIGINT)
    assert code == 0, err
    with BagReader(bag) as reader:
        assert set(reader.info.topic_names) == {"/cmd_vel", "/pose"}
        assert reader.info.topic("/cmd_vel").msgtype == "geometry_msgs/msg/TwistStamped"
        (push,) = extract_pushes(reader, PushTopics(odom="/pose"))
    assert push.commands == 10 and push.twist.tolist() == [0.1, 0.0]
    assert push.robot_start is not None
