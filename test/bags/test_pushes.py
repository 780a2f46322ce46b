"""Pushes found in bags (pure core): command segmentation, shots, poses before and after."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pioneer_push_predictor.bags import BagError, BagReader, BagWriter, make_typestore
from pioneer_push_predictor.bags.pushes import (
    PushTopics,
    command_segments,
    extract_pushes,
    object_description,
    xyz_points,
)

T0 = 1_700_000_000_000_000_000
MS = 1_000_000
TOPICS = PushTopics()
STORE = make_typestore()
T = STORE.types


def _time(ns: int):
    return T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


def _header(ns: int, frame: str = "odom"):
    return T["std_msgs/msg/Header"](stamp=_time(ns), frame_id=frame)


def _pose(x: float, y: float = 0.0):
    return T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.1),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
    )


def _vec(x: float = 0.0, z: float = 0.0):
    return T["geometry_msgs/msg/Vector3"](x=x, y=0.0, z=z)


def _twist(vx: float, wz: float = 0.0):
    return T["geometry_msgs/msg/Twist"](linear=_vec(vx), angular=_vec(z=wz))


def _odom(ns: int, x: float):
    cov = np.zeros(36)
    return T["nav_msgs/msg/Odometry"](
        header=_header(ns),
        child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(x), covariance=cov),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=_twist(0.0), covariance=cov),
    )


def _cloud(ns: int, value: float, point_step: int = 16, pad_row: int = 0):
    """A 2 × 3 organized cloud whose x is ``value`` + pixel index (y = -x, z = 2x)."""
    height, width = 2, 3
    row_step = width * point_step + pad_row
    data = np.zeros(height * row_step, dtype=np.uint8)
    for r in range(height):
        for c in range(width):
            x = value + r * width + c
            start = r * row_step + c * point_step
            data[start : start + 12] = np.frombuffer(np.array([x, -x, 2 * x], "<f4"), np.uint8)
    field = T["sensor_msgs/msg/PointField"]
    fields = [field(name=n, offset=4 * i, datatype=7, count=1) for i, n in enumerate("xyz")]
    return T["sensor_msgs/msg/PointCloud2"](
        header=_header(ns, "camera_depth_optical_frame"),
        height=height,
        width=width,
        fields=fields,
        is_bigendian=False,
        point_step=point_step,
        row_step=row_step,
        data=data,
        is_dense=False,
    )


TYPES = {
    TOPICS.cmd_vel: "geometry_msgs/msg/Twist",
    TOPICS.odom: "nav_msgs/msg/Odometry",
    TOPICS.ground_truth: "geometry_msgs/msg/PoseStamped",
    TOPICS.cloud: "sensor_msgs/msg/PointCloud2",
    TOPICS.description: "std_msgs/msg/String",
}


def _write(path: Path, events: list[tuple[int, str, object]]) -> Path:
    with BagWriter(path, typestore=STORE) as writer:
        for topic in sorted({topic for _t, topic, _m in events}):
            writer.add_topic(topic, TYPES[topic])
        for t, topic, msg in sorted(events, key=lambda e: e[0]):
            writer.write(topic, t, STORE.serialize_cdr(msg, TYPES[topic]))
    return path


def _two_pushes() -> list[tuple[int, str, object]]:
    """Odometry and ground truth every 50 ms for 3 s; a shot at 100, 1500 and 2900 ms;
    push 1: 0.1 m/s at 10 Hz from 200 ms, stopped by a zero twist at 1200 ms; push 2:
    wz 0.2 at 10 Hz from 1700 ms, 5 messages, then silence."""
    ev: list[tuple[int, str, object]] = [(T0, TOPICS.description, T["std_msgs/msg/String"](
        data="type: box\nsize: [0.2, 0.2, 0.2]\nmass: 0.5\n"))]  # fmt: skip
    for k in range(61):
        t = T0 + k * 50 * MS
        ev.append((t, TOPICS.odom, _odom(t, x=k / 100)))
        truth = T["geometry_msgs/msg/PoseStamped"](header=_header(t), pose=_pose(1 + k / 100))
        ev.append((t, TOPICS.ground_truth, truth))
    for i, ms in enumerate((100, 1500, 2900)):
        ev.append((T0 + ms * MS + 1, TOPICS.cloud, _cloud(T0 + ms * MS, 10.0 * i)))
    for k in range(10):
        ev.append((T0 + (200 + 100 * k) * MS + 2, TOPICS.cmd_vel, _twist(0.1)))
    ev.append((T0 + 1200 * MS + 2, TOPICS.cmd_vel, _twist(0.0)))
    for k in range(5):
        ev.append((T0 + (1700 + 100 * k) * MS + 2, TOPICS.cmd_vel, _twist(0.0, 0.2)))
    return ev


def test_extract_two_pushes_with_their_shots_and_poses(tmp_path):
    bag = _write(tmp_path / "bag", _two_pushes())
    with BagReader(bag) as reader:
        first, second = extract_pushes(reader)
        assert object_description(reader).startswith("type: box")

    assert first.start_ns == T0 + 200 * MS + 2 and first.end_ns == T0 + 1200 * MS + 2
    assert first.duration == pytest.approx(1.0)
    np.testing.assert_array_equal(first.twist, [0.1, 0.0])
    assert first.commands == 10
    # Start: the last odometry at or before 200 ms (k = 4); end: the last before push 2.
    assert first.robot_start[0] == pytest.approx(0.04)
    assert first.object_before[0] == pytest.approx(1.04)
    assert first.robot_end[0] == pytest.approx(0.34)  # 1700 ms + 2 ns - 1 → k = 34
    assert first.object_after[0] == pytest.approx(1.34)
    assert first.shot_before.points[0, 0, 0] == 0.0  # the shot at 100 ms
    assert first.shot_after.points[0, 0, 0] == 10.0  # the shot at 1500 ms
    assert first.shot_before.frame_id == "camera_depth_optical_frame"
    assert first.shot_before.robot_pose[0] == pytest.approx(0.02)  # odometry at 100 ms

    # Push 2 ends in silence: one command period (100 ms) after its last message.
    assert second.end_ns == T0 + 2100 * MS + 2 + 100 * MS
    np.testing.assert_array_equal(second.twist, [0.0, 0.2])
    assert second.shot_before.points[0, 0, 0] == 10.0  # 1500 ms: after push 1 ends, too
    assert second.shot_after.points[0, 0, 0] == 20.0
    assert second.robot_end[0] == pytest.approx(0.60)  # the bag's last odometry


def test_bag_without_ground_truth_or_camera(tmp_path):
    events = [e for e in _two_pushes() if e[1] in (TOPICS.cmd_vel, TOPICS.odom)]
    with BagReader(_write(tmp_path / "bag", events)) as reader:
        pushes = extract_pushes(reader)
        assert object_description(reader) is None
    assert len(pushes) == 2
    assert all(p.object_before is None and p.object_after is None for p in pushes)
    assert all(p.shot_before is None and p.shot_after is None for p in pushes)
    assert pushes[0].robot_start is not None


def test_bag_without_cmd_vel_is_refused(tmp_path):
    events = [e for e in _two_pushes() if e[1] == TOPICS.odom]
    with BagReader(_write(tmp_path / "bag", events)) as reader:
        with pytest.raises(BagError, match="has no /cmd_vel: no pushes"):
            extract_pushes(reader)


@pytest.mark.parametrize(
    ("times_ms", "twists", "expected"),
    [
        ([0, 100, 200, 300], [(0.1, 0)] * 3 + [(0, 0)], [(0, 300, 3)]),
        ([0, 100, 200], [(0.1, 0)] * 3, [(0, 300, 3)]),  # silence: + one period
        ([0, 100, 900, 1000], [(0.1, 0)] * 4, [(0, 200, 2), (900, 1100, 2)]),  # gap > 0.6 s
        ([0, 100, 200, 300], [(0.1, 0), (0.1, 0), (0, 0.2), (0, 0)], [(0, 200, 2), (200, 300, 1)]),
        ([0, 100], [(0, 0), (0, 0)], []),
        ([0], [(0.1, 0)], [(0, 600, 1)]),  # a lone command lasts the timeout
    ],
    ids=["stopped", "silent", "gap", "changed", "zeros", "lone"],
)
def test_command_segments(times_ms, twists, expected):
    segments = command_segments([t * MS for t in times_ms], np.array(twists, dtype=float))
    assert [(s.start_ns // MS, s.end_ns // MS, s.commands) for s in segments] == expected


@pytest.mark.parametrize(("point_step", "pad_row"), [(12, 0), (16, 0), (16, 8)])
def test_xyz_points_reads_every_layout(point_step, pad_row):
    points = xyz_points(_cloud(0, 1.0, point_step, pad_row))
    assert points.shape == (2, 3, 3) and points.dtype == np.float32
    np.testing.assert_array_equal(points[..., 0].ravel(), np.arange(6) + 1.0)
    np.testing.assert_array_equal(points[..., 2], 2 * points[..., 0])


def test_xyz_points_refuses_a_bad_layout():
    cloud = _cloud(0, 1.0)
    cloud.fields[1].datatype = 8  # float64
    with pytest.raises(BagError, match="field 'y' must be float32 at offset 4"):
        xyz_points(cloud)
    short = _cloud(0, 1.0)
    short.data = short.data[:-1]
    with pytest.raises(BagError, match="cloud layout is inconsistent"):
        xyz_points(short)
