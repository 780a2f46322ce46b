"""``pioneer-push record`` killed with SIGKILL: what it had flushed is recovered.

A real ``record`` process records a numbered stream of small messages (cmd_vel-sized, the
kind that fills a 1 MiB mcap chunk only every few minutes) and a camera-sized one over DDS;
it is killed with SIGKILL, without a chance to close the bag. ``bag-recover`` then
rewrites what the truncated file holds into a complete bag: every recovered message is one
that was sent, in order, and the messages older than the recorder's flush period (plus
delivery slack) are all there.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy")
from geometry_msgs.msg import Twist  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402

from pioneer_push_predictor.bags import BagReader  # noqa: E402
from pioneer_push_predictor.ros.recorder import FLUSH_PERIOD_S  # noqa: E402

RATE_HZ = 50.0
RECORD_S = 4.0
#: Messages sent in the last FLUSH_PERIOD_S + this (s) before the kill may be lost.
SLACK_S = 1.5
STARTUP_S = 60.0


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-m", "pioneer_push_predictor.cli", *args]


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_sigkilled_recording_is_recovered_up_to_the_last_flush(tmp_path, storage):
    bag = tmp_path / "killed"
    recorder = subprocess.Popen(
        _cli("record", "--out", str(bag), "--topics", "/fault_cmd", "--storage", storage),
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )  # fmt: skip
    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("fault_record_publisher", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    sent: list[tuple[float, float]] = []  # (wall time, value)
    try:
        pub = node.create_publisher(Twist, "/fault_cmd", QoSProfile(depth=100))
        deadline = time.monotonic() + STARTUP_S
        while pub.get_subscription_count() == 0:
            assert recorder.poll() is None, recorder.stdout.read()
            assert time.monotonic() < deadline, "record did not subscribe"
            time.sleep(0.05)
        time.sleep(0.5)  # the subscription is matched both ways
        start = time.monotonic()
        k = 0
        while time.monotonic() - start < RECORD_S:
            msg = Twist()
            msg.linear.x = float(k)
            pub.publish(msg)
            sent.append((time.monotonic(), float(k)))
            k += 1
            time.sleep(max(0.0, start + k / RATE_HZ - time.monotonic()))
        killed_at = time.monotonic()
        recorder.send_signal(signal.SIGKILL)
        recorder.wait(timeout=10.0)
    finally:
        if recorder.poll() is None:
            recorder.kill()
            recorder.wait()
        executor.shutdown(timeout_sec=5.0)
        spinner.join(timeout=5.0)
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert recorder.returncode == -signal.SIGKILL

    fixed = tmp_path / "fixed"
    done = subprocess.run(_cli("bag-recover", str(bag), str(fixed), "--json"),
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    assert done.returncode == 0, done.stdout + done.stderr
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    with BagReader(fixed) as reader:
        values = [
            store.deserialize_cdr(m.data, m.msgtype).linear.x
            for m in reader.messages(["/fault_cmd"])
        ]
    assert summary["written"].get("/fault_cmd", 0) == len(values)
    sent_values = [v for _, v in sent]
    assert values == sent_values[: len(values)], "a prefix of what was sent, in order"
    must_have = [v for t, v in sent if t < killed_at - FLUSH_PERIOD_S - SLACK_S]
    assert len(values) >= len(must_have), (
        f"{storage}: recovered {len(values)} of {len(sent)} sent; every one older than "
        f"{FLUSH_PERIOD_S + SLACK_S:g} s before the kill ({len(must_have)}) should be there"
    )


def test_stopping_drains_every_queued_message_while_flushes_are_due(tmp_path):
    """On a stop the recorder writes what the middleware already holds, even when a flush is
    due at every spin (a flush once took the drain's spin, the drain saw no new message and
    ended: a recording stopped on a loaded machine kept 0 of 500 acknowledged messages)."""
    from std_msgs.msg import UInt32

    from pioneer_push_predictor.bags import BagWriter, Storage
    from pioneer_push_predictor.ros.recorder import BagRecorder

    n = 200
    topic = f"/drain_numbers_{os.getpid()}"
    context = rclpy.context.Context()
    rclpy.init(context=context)
    source = rclpy.create_node("drain_source", context=context)
    writer = BagWriter(tmp_path / "bag", Storage.SQLITE3)
    recorder = None
    try:
        pub = source.create_publisher(UInt32, topic, QoSProfile(depth=n))
        recorder = BagRecorder(writer, [topic], flush_period_s=1e-3, context=context)
        deadline = time.monotonic() + STARTUP_S
        while pub.get_subscription_count() == 0:
            assert time.monotonic() < deadline, "the recorder did not subscribe"
            recorder.discover()
            time.sleep(0.05)
        for i in range(n):
            pub.publish(UInt32(data=i))
        assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
        time.sleep(0.05)  # the flush timer is due
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(recorder)
        recorder.drain(executor, 0.05)
        assert writer.counts.get(topic, 0) == n
    finally:
        if recorder is not None:
            recorder.destroy_node()
        writer.close()
        source.destroy_node()
        rclpy.shutdown(context=context)
