"""The shipped sample bags (``bags/``): complete, small, and each holds one usable push."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from pioneer_push_predictor.bags import BagReader, make_typestore
from pioneer_push_predictor.bags.pushes import extract_pushes, nearest_link, object_description
from pioneer_push_predictor.robot import Link
from pioneer_push_predictor.sim import parse_object

BAGS = Path(__file__).resolve().parents[2] / "bags"
SAMPLES = {"cuboid_front_push": Link.FRONT, "cylinder_side_push": Link.SIDE}
TOPICS = {
    "/camera/depth/points": "sensor_msgs/msg/PointCloud2",
    "/cmd_vel": "geometry_msgs/msg/Twist",
    "/odom": "nav_msgs/msg/Odometry",
    "/object/ground_truth": "geometry_msgs/msg/PoseStamped",
    "/object/description": "std_msgs/msg/String",
}
MAX_BYTES = 10_000_000
#: cmd_vel "held at >= 10 Hz": no gap in a push longer than this (s; 10 Hz + jitter).
MAX_CMD_GAP_S = 0.15


def test_every_sample_bag_is_listed_in_the_readme():
    readme = (BAGS / "README.md").read_text(encoding="utf-8")
    found = sorted(p.parent.name for p in BAGS.glob("*/metadata.yaml"))
    assert found == sorted(SAMPLES)
    for name in found:
        assert f"`{name}/`" in readme


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_sample_bag_is_complete_and_small(name):
    bag = BAGS / name
    assert sum(f.stat().st_size for f in bag.iterdir()) <= MAX_BYTES
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    listed = {
        t["topic_metadata"]["name"]: (t["topic_metadata"]["type"], t["message_count"])
        for t in meta["topics_with_message_count"]
    }
    assert {topic: kind for topic, (kind, _n) in listed.items()} == TOPICS
    # Counted by two independent readers: rosbags' AnyReader and the mcap library's own.
    with AnyReader([bag], default_typestore=make_typestore()) as reader:
        counted = Counter(c.topic for c, _t, _raw in reader.messages())
    (mcap_file,) = bag.glob("*.mcap")
    with mcap_file.open("rb") as f:
        mcap_counted = Counter(channel.topic for _s, channel, _m in make_reader(f).iter_messages())
    assert counted == mcap_counted == {topic: n for topic, (_k, n) in listed.items()}
    assert sum(counted.values()) == meta["message_count"]
    assert listed["/camera/depth/points"][1] == 2 and listed["/object/description"][1] == 1


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_sample_bag_holds_one_push_with_everything_around_it(name):
    with BagReader(BAGS / name) as reader:
        (push,) = extract_pushes(reader)
        spec = parse_object(object_description(reader))
        cmd_times = [m.timestamp_ns for m in reader.messages(["/cmd_vel"])]
    assert spec.friction == 0.25
    np.testing.assert_allclose(push.twist, [0.1, 0.0])
    gaps = np.diff(cmd_times[: push.commands]) / 1e9
    assert gaps.max() < MAX_CMD_GAP_S
    assert push.shot_before.time_ns < push.start_ns < push.end_ns < push.shot_after.time_ns
    assert push.shot_before.points.shape == (480, 640, 3)
    np.testing.assert_allclose(push.robot_start, [0, 0, 0, 0, 0, 0, 1], atol=1e-6)
    moved = np.linalg.norm(push.object_after[:2] - push.object_before[:2])
    assert moved > 0.05, "the object was not pushed"
    link, _distance = nearest_link(push.shot_before, push.robot_start)
    assert link is SAMPLES[name]
