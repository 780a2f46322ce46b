"""Recorded pushes in a bag (pure core): what the robot saw, did, and what the object did.

A **push** is a run of ``cmd_vel`` messages (``geometry_msgs/Twist``, or ``TwistStamped`` as
Jazzy's navigation stack sends them) holding one non-zero twist, each within
``timeout_s`` (the driver's command timeout) of the one before. It starts at the first of
them and ends at the next message that commands something else (usually a zero twist),
or, when ``cmd_vel`` falls silent, one command period after the last (the driver keeps
the command until its timeout; a command period is the median gap of the run, at most
``timeout_s``).

For each push :func:`extract_pushes` collects, from whatever the bag has:

- ``shot_before``: the last camera shot received before the push starts (the predictor's
  input), with the robot's pose when it was taken; ``shot_after``: the first shot after
  the push ends and before the next push;
- ``robot_start``: the last ``/odom`` pose at or before the start (the pose to reset a
  simulated robot to); ``robot_end``: the last one before the next push (or the end);
- ``object_before`` / ``object_after``: the same from ``/object/ground_truth`` (simulated
  or motion-captured bags), else None; :func:`object_pose_from_shot` estimates them from
  the shots instead (paper §V-B).

Times are the bag's receive times (ns since the epoch), the one clock every topic shares.
Poses are ``(7,)`` ``[x, y, z, qx, qy, qz, qw]`` in ``odom``; twists ``(vx, wz)`` in
``base_link`` (m/s, rad/s); clouds ``(H, W, 3)`` float32 in the camera's optical frame,
NaN where there was no return. Clouds are decoded only for the shots kept, so a long bag
with a fast camera costs memory for two shots per push.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from pioneer_push_predictor import robot
from pioneer_push_predictor.bags.errors import BagError
from pioneer_push_predictor.bags.reader import BagMessage, BagReader
from pioneer_push_predictor.camera import CameraMount
from pioneer_push_predictor.geometry import compose
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.rng import RngLike
from pioneer_push_predictor.robot import Link

NS_PER_S = 1_000_000_000
#: The driver's command timeout (0.6 s, as the RosAria port).
CMD_TIMEOUT_S = 0.6
#: Twists whose components differ by less than this are "the same command"; a twist
#: with both components below it is "stop".
TWIST_TOLERANCE = 1e-6
#: sensor_msgs/PointField FLOAT32.
_FLOAT32 = 7
TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
#: Command types a push is read from.
COMMAND_TYPES = (TWIST, TWIST_STAMPED)
ODOMETRY = "nav_msgs/msg/Odometry"


@dataclass(frozen=True)
class PushTopics:
    """Topic names of a push bag (the package's defaults; a real robot's may differ: ros2aria
    publishes odometry on ``odom``, p2os-derived drivers and the RosAria port on ``pose``)."""

    cmd_vel: str = "/cmd_vel"
    odom: str = "/odom"
    cloud: str = "/camera/depth/points"
    ground_truth: str = "/object/ground_truth"
    description: str = "/object/description"


#: The package's default topic names (docs/interfaces.md).
DEFAULT_TOPICS = PushTopics()


class RecordedShot(NamedTuple):
    """One camera shot: receive time (ns), header stamp (s), frame, ``(H, W, 3)`` points, and
    ``robot_pose`` ``(7,)`` (the ``/odom`` pose nearest in stamp; None without odometry)."""

    time_ns: int
    stamp: float
    frame_id: str
    points: FloatArray
    robot_pose: FloatArray | None


@dataclass(frozen=True)
class RecordedPush:
    """One push found in a bag (see the module docstring for each field's source)."""

    index: int
    start_ns: int
    end_ns: int
    twist: FloatArray  # (2,) (vx m/s, wz rad/s), base_link
    commands: int  # cmd_vel messages holding it
    robot_start: FloatArray | None
    robot_end: FloatArray | None
    object_before: FloatArray | None
    object_after: FloatArray | None
    shot_before: RecordedShot | None
    shot_after: RecordedShot | None

    @property
    def duration(self) -> float:
        """Seconds the command was held."""
        return (self.end_ns - self.start_ns) / NS_PER_S


class Segment(NamedTuple):
    """A held command: ``[start_ns, end_ns)``, the twist, and how many messages held it."""

    start_ns: int
    end_ns: int
    twist: FloatArray
    commands: int


def command_segments(
    times_ns: Sequence[int],
    twists: np.ndarray,
    timeout_s: float = CMD_TIMEOUT_S,
    tolerance: float = TWIST_TOLERANCE,
) -> list[Segment]:
    """The held non-zero commands in a ``cmd_vel`` stream (rules in the module docstring).

    ``times_ns`` ``(N,)`` increasing, ``twists`` ``(N, 2)``.
    """
    times = np.asarray(times_ns, dtype=np.int64)
    twists = np.asarray(twists, dtype=np.float64).reshape(-1, 2)
    timeout_ns = int(timeout_s * NS_PER_S)
    segments: list[Segment] = []
    i, n = 0, len(times)
    while i < n:
        if np.all(np.abs(twists[i]) < tolerance):
            i += 1
            continue
        j = i
        while (
            j + 1 < n
            and np.all(np.abs(twists[j + 1] - twists[i]) < tolerance)
            and times[j + 1] - times[j] <= timeout_ns
        ):
            j += 1
        if j + 1 < n and times[j + 1] - times[j] <= timeout_ns:
            end = int(times[j + 1])  # superseded by another command
        else:
            gaps = np.diff(times[i : j + 1])
            period = int(np.median(gaps)) if len(gaps) else timeout_ns
            end = int(times[j]) + min(period, timeout_ns)
        segments.append(Segment(int(times[i]), end, twists[i].copy(), j - i + 1))
        i = j + 1
    return segments


def xyz_points(msg: Any) -> FloatArray:
    """``(H, W, 3)`` float32 points of a rosbags ``sensor_msgs/PointCloud2``.

    Raises:
        BagError: x, y, z are not little-endian float32 at offsets 0, 4, 8, or the data
            size does not match the layout.
    """
    fields = {f.name: (f.offset, f.datatype) for f in msg.fields}
    for i, name in enumerate("xyz"):
        if fields.get(name) != (4 * i, _FLOAT32):
            got = fields.get(name)
            text = f"cloud field {name!r} must be float32 at offset {4 * i}, got {got}"
            raise BagError(text)
    data = np.asarray(msg.data, dtype=np.uint8)
    if (
        msg.is_bigendian
        or msg.point_step < 12
        or msg.row_step < msg.width * msg.point_step
        or len(data) != msg.row_step * msg.height
    ):
        text = (
            f"cloud layout is inconsistent: {msg.width}x{msg.height}, point_step "
            f"{msg.point_step}, row_step {msg.row_step}, {len(data)} bytes"
        )
        raise BagError(text)
    rows = data.reshape(msg.height, msg.row_step)[:, : msg.width * msg.point_step]
    raw = np.ascontiguousarray(rows).reshape(msg.height, msg.width, msg.point_step)
    return raw[:, :, :12].copy().view("<f4").reshape(msg.height, msg.width, 3)


def _pose(msg: Any) -> FloatArray:
    p, o = msg.position, msg.orientation
    return np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w], dtype=np.float64)


def _stamp(header: Any) -> float:
    return header.stamp.sec + header.stamp.nanosec / NS_PER_S


class _Track(NamedTuple):
    """Poses of one topic: receive times (ns), header stamps (s), ``(N, 7)`` poses."""

    times: list[int]
    stamps: list[float]
    poses: list[FloatArray]

    def last_at_or_before(self, t_ns: int) -> FloatArray | None:
        k = bisect.bisect_right(self.times, t_ns) - 1
        return self.poses[k] if k >= 0 else None

    def nearest_stamp(self, stamp: float) -> FloatArray | None:
        if not self.stamps:
            return None
        k = bisect.bisect_left(self.stamps, stamp)
        near = [c for c in (k - 1, k) if 0 <= c < len(self.stamps)]
        return self.poses[min(near, key=lambda c: abs(self.stamps[c] - stamp))]


def _track(reader: BagReader, topic: str, pose_of) -> _Track:
    track = _Track([], [], [])
    if topic not in reader.info.topic_names:
        return track
    for message in reader.messages([topic]):
        msg = reader.decode(message)
        track.times.append(message.timestamp_ns)
        track.stamps.append(_stamp(msg.header))
        track.poses.append(pose_of(msg))
    return track


def object_description(reader: BagReader, topics: PushTopics = PushTopics()) -> str | None:
    """The object file YAML on ``/object/description`` (the first message), if recorded."""
    if topics.description not in reader.info.topic_names:
        return None
    for message in reader.messages([topics.description]):
        return str(reader.decode(message).data)
    return None


def topics_of_type(reader: BagReader, msgtypes: Sequence[str]) -> list[str]:
    """The bag's topics whose type is one of ``msgtypes``."""
    return [t.name for t in reader.info.topics if t.msgtype in msgtypes]


def _hint(reader: BagReader, msgtypes: Sequence[str], role: str) -> str:
    found = topics_of_type(reader, msgtypes)
    if not found:
        return ""
    return f"; it has {', '.join(found)}: choose that as the {role} topic"


def odometry_hint(reader: BagReader, topics: PushTopics = PushTopics()) -> str:
    """Why a bag gives no robot poses, when its odometry topic is missing ("" otherwise)."""
    if topics.odom in reader.info.topic_names:
        return ""
    return f"the bag has no {topics.odom}{_hint(reader, (ODOMETRY,), 'odometry')}"


def twist_of(msg: Any, msgtype: str) -> tuple[float, float]:
    """``(vx, wz)`` of a rosbags ``Twist`` or ``TwistStamped`` message.

    Raises:
        BagError: ``msgtype`` is neither.
    """
    if msgtype == TWIST_STAMPED:
        msg = msg.twist
    elif msgtype != TWIST:
        text = f"a command must be {TWIST} or {TWIST_STAMPED}, not {msgtype}"
        raise BagError(text)
    return float(msg.linear.x), float(msg.angular.z)


def extract_pushes(
    reader: BagReader,
    topics: PushTopics = PushTopics(),
    timeout_s: float = CMD_TIMEOUT_S,
) -> list[RecordedPush]:
    """Every push in the bag, in time order (see the module docstring).

    Raises:
        BagError: the bag has no ``cmd_vel`` topic (or one of another type), or a message
            does not decode.
    """
    names = reader.info.topic_names
    if topics.cmd_vel not in names:
        hint = _hint(reader, COMMAND_TYPES, "command")
        msg = f"bag {reader.path} has no {topics.cmd_vel}: no pushes to find{hint}"
        raise BagError(msg)
    cmd_type = reader.info.topic(topics.cmd_vel).msgtype
    if cmd_type not in COMMAND_TYPES:
        msg = (
            f"bag {reader.path}: {topics.cmd_vel} is {cmd_type}, not {TWIST} or "
            f"{TWIST_STAMPED}: no pushes to find"
        )
        raise BagError(msg)
    if topics.odom in names and reader.info.topic(topics.odom).msgtype != ODOMETRY:
        msg = (
            f"bag {reader.path}: {topics.odom} is {reader.info.topic(topics.odom).msgtype}, "
            f"not {ODOMETRY}{_hint(reader, (ODOMETRY,), 'odometry')}"
        )
        raise BagError(msg)
    times, twists = [], []
    for message in reader.messages([topics.cmd_vel]):
        times.append(message.timestamp_ns)
        twists.append(twist_of(reader.decode(message), message.msgtype))
    segments = command_segments(times, np.array(twists), timeout_s)
    odom = _track(reader, topics.odom, lambda m: _pose(m.pose.pose))
    truth = _track(reader, topics.ground_truth, lambda m: _pose(m.pose))
    before, after = _pick_shots(reader, topics.cloud, segments, odom)
    end_ns = reader.info.end_ns
    pushes = []
    for k, seg in enumerate(segments):
        until = segments[k + 1].start_ns - 1 if k + 1 < len(segments) else end_ns
        pushes.append(
            RecordedPush(
                index=k,
                start_ns=seg.start_ns,
                end_ns=seg.end_ns,
                twist=seg.twist,
                commands=seg.commands,
                robot_start=odom.last_at_or_before(seg.start_ns),
                robot_end=odom.last_at_or_before(until) if until >= seg.end_ns else None,
                object_before=truth.last_at_or_before(seg.start_ns),
                object_after=truth.last_at_or_before(until) if until >= seg.end_ns else None,
                shot_before=before[k],
                shot_after=after[k],
            )
        )
    return pushes


def _pick_shots(
    reader: BagReader, topic: str, segments: list[Segment], odom: _Track
) -> tuple[list[RecordedShot | None], list[RecordedShot | None]]:
    """For each segment the last shot before its start and the first after its end
    (before the next segment's start); only those clouds are decoded."""
    n = len(segments)
    chosen_before: list[BagMessage | None] = [None] * n
    chosen_after: list[BagMessage | None] = [None] * n
    if topic in reader.info.topic_names and n:
        starts = [s.start_ns for s in segments]
        for message in reader.messages([topic]):
            t = message.timestamp_ns
            k = bisect.bisect_right(starts, t)  # segments starting after t: k, k+1, ...
            if k < n:
                chosen_before[k] = message  # later shots overwrite: the last one wins
            j = k - 1  # the segment that started at or before t
            if j >= 0 and t >= segments[j].end_ns and chosen_after[j] is None:
                chosen_after[j] = message

    def shot(message: BagMessage | None) -> RecordedShot | None:
        if message is None:
            return None
        msg = reader.decode(message)
        stamp = _stamp(msg.header)
        robot_pose = odom.nearest_stamp(stamp) if stamp > 0 else None
        if robot_pose is None:
            robot_pose = odom.last_at_or_before(message.timestamp_ns)
        points = xyz_points(msg)
        return RecordedShot(
            message.timestamp_ns, stamp, str(msg.header.frame_id), points, robot_pose
        )

    return [shot(m) for m in chosen_before], [shot(m) for m in chosen_after]


def _object_points(shot: RecordedShot, mount: CameraMount | None, rng: RngLike) -> FloatArray:
    """``(M, 3)`` the object's points (odom) segmented from ``shot``."""
    from pioneer_push_predictor.features import FeatureParams, FeaturesError, segment_object

    if shot.robot_pose is None:
        msg = "the shot has no robot pose (no /odom in the bag): cannot place it in odom"
        raise BagError(msg)
    mount = mount if mount is not None else CameraMount()
    camera_pose = compose(shot.robot_pose, mount.base_T_optical)
    try:
        return segment_object(shot.points, camera_pose, FeatureParams(), rng).object_points
    except FeaturesError as err:
        msg = f"no object in the shot at {shot.stamp:.3f} s: {err}"
        raise BagError(msg) from err


def object_pose_from_shot(
    shot: RecordedShot, mount: CameraMount | None = None, rng: RngLike = 0
) -> FloatArray:
    """``(7,)`` the object's pose estimated from one shot (paper §V-B: centroid of the
    visible points, axes of their covariance) — for bags without ground truth.

    Raises:
        BagError: the shot has no robot pose, or no object can be segmented in it.
    """
    from pioneer_push_predictor.features import estimate_object_pose

    return estimate_object_pose(_object_points(shot, mount, rng))


def nearest_link(
    shot: RecordedShot, robot_pose: FloatArray, mount: CameraMount | None = None, rng: RngLike = 0
) -> tuple[Link, float]:
    """The bumper link nearest the object seen in ``shot``, and its distance (m), with the
    robot at ``robot_pose``: the link a push from there starts with. Distances are taken
    in the ground plane (the camera sees the object's top, not the face the link touches).

    Raises:
        BagError: as :func:`object_pose_from_shot`.
    """
    distances = link_distances(_object_points(shot, mount, rng), robot_pose)
    best = min(distances, key=distances.__getitem__)
    return best, distances[best]


def link_distances(object_points: FloatArray, robot_pose: FloatArray) -> dict[Link, float]:
    """``{link: distance (m)}`` from each bumper link's face to the nearest of the object's
    points ``(M, 3)`` (odom), with the robot at ``robot_pose``, in the ground plane (the
    points are moved to the links' height: a camera sees the object's top, not the face a
    link touches)."""
    points = np.array(object_points, dtype=np.float64).reshape(-1, 3)
    points[:, 2] = robot.LINK_Z_CENTRE
    distances = {}
    for link in robot.Link:
        link_pose = robot.link_pose_from_base(robot_pose, link)
        distances[link] = float(robot.distance_to_link_face(points, link_pose, link).min())
    return distances
