"""Push bags written without DDS (pure core): the driver's topics and messages, in CDR.

:func:`write_push_bag` writes pushes as the fake driver and a pushing node would put them on
the wire — ``/camera/depth/points`` (``sensor_msgs/PointCloud2``, x/y/z float32, point_step
16, the optical frame, ``is_dense`` false as the driver), ``/cmd_vel`` (``Twist``, or
``TwistStamped`` on request, at :data:`CMD_RATE_HZ`, then one zero twist), ``/odom``
(``nav_msgs/Odometry`` ``odom`` → ``base_link``) and ``/object/ground_truth``
(``PoseStamped`` in ``odom``) — serialized through the rosbags typestore with
:class:`~pioneer_push_predictor.bags.writer.BagWriter`. It turns pushes simulated in memory
(e.g. a training set) into bags that
:func:`~pioneer_push_predictor.bags.pushes.extract_pushes` reads back as a robot's.

Per push, from its start time ``t``: odometry at the shot's robot pose and ground truth at
``t``; the shot at ``t + 10 ms``; odometry at the start pose at ``t + 100 ms`` (the robot
moved there: bags need not be continuous); the command from ``t + 200 ms``, held for the
push's duration; odometry and ground truth after it :data:`SETTLE_NS` after the stop; the
optional shot after it 10 ms later. Header stamps equal receive times.

A bag's pushes follow one another: :func:`~pioneer_push_predictor.bags.pushes.extract_pushes`
takes a push's "after" state from the last poses before the next push starts, so a push
that starts from a reset world (as a training set's pushes) goes into a bag of its own.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from pioneer_push_predictor.bags.errors import BagError
from pioneer_push_predictor.bags.pushes import (
    DEFAULT_TOPICS,
    NS_PER_S,
    TWIST,
    TWIST_STAMPED,
    PushTopics,
)
from pioneer_push_predictor.bags.writer import BagWriter, Compression, Storage
from pioneer_push_predictor.geometry.se3 import FloatArray

#: The command rate while a push is held (as ``scripts/record_sample_bags.py``).
CMD_RATE_HZ = 10.0
#: Where the first push starts (ns since the epoch).
T0_NS = 1_700_000_000_000_000_000
MS = 1_000_000
#: Time from the stop command to the "after" odometry and ground truth.
SETTLE_NS = 500 * MS
ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
CAMERA_FRAME = "camera_depth_optical_frame"
TYPES = {
    "cmd_vel": "geometry_msgs/msg/Twist",
    "odom": "nav_msgs/msg/Odometry",
    "cloud": "sensor_msgs/msg/PointCloud2",
    "ground_truth": "geometry_msgs/msg/PoseStamped",
}
_FLOAT32 = 7


class PushToWrite(NamedTuple):
    """One push to write. Poses ``(7,)`` ``[x, y, z, qx, qy, qz, qw]`` in ``odom``; ``shot``
    ``(H, W, 3)`` points in the optical frame (NaN: no return) taken with the robot at
    ``shot_robot_pose``; ``twist`` ``(vx m/s, wz rad/s)`` held ``duration`` s;
    ``object_start``/``object_end`` written as ground truth unless None; ``shot_after``
    (taken at ``robot_end``) optional."""

    shot: FloatArray
    shot_robot_pose: FloatArray
    robot_start: FloatArray
    twist: FloatArray
    duration: float
    robot_end: FloatArray
    object_start: FloatArray | None = None
    object_end: FloatArray | None = None
    shot_after: FloatArray | None = None


class _Messages:
    """rosbags message builders over one typestore."""

    def __init__(self, store) -> None:
        self.store = store
        self.t = store.types

    def time(self, ns: int):
        return self.t["builtin_interfaces/msg/Time"](sec=ns // NS_PER_S, nanosec=ns % NS_PER_S)

    def header(self, ns: int, frame: str):
        return self.t["std_msgs/msg/Header"](stamp=self.time(ns), frame_id=frame)

    def pose(self, pose: FloatArray):
        p = [float(v) for v in np.asarray(pose, dtype=np.float64).reshape(7)]
        return self.t["geometry_msgs/msg/Pose"](
            position=self.t["geometry_msgs/msg/Point"](x=p[0], y=p[1], z=p[2]),
            orientation=self.t["geometry_msgs/msg/Quaternion"](x=p[3], y=p[4], z=p[5], w=p[6]),
        )

    def twist(self, vx: float, wz: float):
        vec = self.t["geometry_msgs/msg/Vector3"]
        return self.t["geometry_msgs/msg/Twist"](
            linear=vec(x=float(vx), y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=float(wz))
        )

    def command(self, ns: int, vx: float, wz: float, msgtype: str):
        """A ``Twist``, or a ``TwistStamped`` in ``base_link`` stamped ``ns``."""
        twist = self.twist(vx, wz)
        if msgtype == TWIST_STAMPED:
            return self.t[TWIST_STAMPED](header=self.header(ns, BASE_FRAME), twist=twist)
        return twist

    def odometry(self, ns: int, pose: FloatArray):
        cov = np.zeros(36)
        return self.t["nav_msgs/msg/Odometry"](
            header=self.header(ns, ODOM_FRAME),
            child_frame_id=BASE_FRAME,
            pose=self.t["geometry_msgs/msg/PoseWithCovariance"](
                pose=self.pose(pose), covariance=cov
            ),
            twist=self.t["geometry_msgs/msg/TwistWithCovariance"](
                twist=self.twist(0.0, 0.0), covariance=cov
            ),
        )

    def pose_stamped(self, ns: int, pose: FloatArray):
        return self.t["geometry_msgs/msg/PoseStamped"](
            header=self.header(ns, ODOM_FRAME), pose=self.pose(pose)
        )

    def cloud(self, ns: int, points: FloatArray):
        pts = np.asarray(points, dtype=np.float32)
        height, width = pts.shape[:2]
        packed = np.zeros((height, width, 4), dtype="<f4")
        packed[..., :3] = pts
        field = self.t["sensor_msgs/msg/PointField"]
        fields = [
            field(name=n, offset=4 * i, datatype=_FLOAT32, count=1) for i, n in enumerate("xyz")
        ]
        return self.t["sensor_msgs/msg/PointCloud2"](
            header=self.header(ns, CAMERA_FRAME),
            height=height,
            width=width,
            fields=fields,
            is_bigendian=False,
            point_step=16,
            row_step=16 * width,
            data=packed.reshape(-1).view(np.uint8),
            is_dense=False,
        )


def write_push_bag(
    path: Path | str,
    pushes: Sequence[PushToWrite],
    topics: PushTopics = DEFAULT_TOPICS,
    storage: Storage = Storage.MCAP,
    compression: Compression = Compression.ZSTD,
    typestore=None,
    cmd_vel_type: str = TWIST,
) -> Path:
    """Write ``pushes`` (in order) into a new bag at ``path`` (timeline in the module
    docstring); returns ``path``. ``cmd_vel_type``: ``geometry_msgs/msg/Twist`` or
    ``geometry_msgs/msg/TwistStamped`` (Jazzy's navigation stack).

    Raises:
        BagError: ``path`` exists or cannot be written.
    """
    from pioneer_push_predictor.bags.types import make_typestore

    if cmd_vel_type not in (TWIST, TWIST_STAMPED):
        msg = f"cmd_vel_type must be {TWIST} or {TWIST_STAMPED}, not {cmd_vel_type}"
        raise BagError(msg)
    types = dict(TYPES, cmd_vel=cmd_vel_type)
    store = typestore if typestore is not None else make_typestore()
    m = _Messages(store)
    period = round(NS_PER_S / CMD_RATE_HZ)
    names = {key: getattr(topics, key) for key in TYPES}
    events: list[tuple[int, str, object]] = []
    t = T0_NS
    for push in pushes:
        events.append((t, "odom", m.odometry(t, push.shot_robot_pose)))
        if push.object_start is not None:
            events.append((t, "ground_truth", m.pose_stamped(t, push.object_start)))
        events.append((t + 10 * MS, "cloud", m.cloud(t + 10 * MS, push.shot)))
        events.append((t + 100 * MS, "odom", m.odometry(t + 100 * MS, push.robot_start)))
        start = t + 200 * MS
        held = round(push.duration * NS_PER_S)
        vx, wz = np.asarray(push.twist, dtype=np.float64).reshape(2)
        k = 0
        while k * period < held:
            ns = start + k * period
            events.append((ns, "cmd_vel", m.command(ns, vx, wz, cmd_vel_type)))
            k += 1
        stop = start + held
        events.append((stop, "cmd_vel", m.command(stop, 0.0, 0.0, cmd_vel_type)))
        after = stop + SETTLE_NS
        events.append((after, "odom", m.odometry(after, push.robot_end)))
        if push.object_end is not None:
            events.append((after, "ground_truth", m.pose_stamped(after, push.object_end)))
        if push.shot_after is not None:
            events.append((after + 10 * MS, "cloud", m.cloud(after + 10 * MS, push.shot_after)))
        t = after + SETTLE_NS
    path = Path(path)
    with BagWriter(path, storage, compression, typestore=store) as writer:
        for key in sorted({key for _t, key, _m in events}):
            writer.add_topic(names[key], types[key])
        for ns, key, message in sorted(events, key=lambda e: e[0]):
            writer.write(names[key], ns, store.serialize_cdr(message, types[key]))
    return path
