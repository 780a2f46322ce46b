"""Bridges between the bag core (rosbags records, CDR bytes) and rclpy.

Message classes are found by type name; QoS profiles are converted between rclpy's
:class:`~rclpy.qos.QoSProfile` and rosbags' ``Qos`` (the form bags store).
"""

from __future__ import annotations

import importlib
from enum import Enum
from pathlib import Path
from typing import TypeVar

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability

from pioneer_push_predictor.bags import BagError, time_from_ns, time_to_ns

#: A rosbags QoS enum.
_E = TypeVar("_E", bound=Enum)


def message_class(msgtype: str) -> type:
    """The rclpy message class of ``package/msg/Name`` (or ``package/srv/Name_Request``...).

    Raises:
        BagError: the type's Python package is not installed here.
    """
    parts = msgtype.split("/")
    if len(parts) != 3 or not all(parts):
        msg = f"malformed message type name {msgtype!r} (expected package/msg/Name)"
        raise BagError(msg)
    package, kind, name = parts
    try:
        module = importlib.import_module(f"{package}.{kind}")
        if kind == "srv" and "_" in name:
            service, part = name.rsplit("_", 1)
            return getattr(getattr(module, service), part)
        return getattr(module, name)
    except (ImportError, AttributeError) as err:
        msg = f"message type {msgtype} is not installed here (no Python module {package}.{kind})"
        raise BagError(msg) from err


def find_msg_definition(msgtype: str) -> str | None:
    """The installed ``.msg`` text of ``msgtype`` (from its package's share folder), if any."""
    package, kind, name = (msgtype.split("/") + ["", "", ""])[:3]
    if kind != "msg":
        return None
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )
    except ImportError:
        return None
    try:
        path = Path(get_package_share_directory(package)) / "msg" / f"{name}.msg"
    except (PackageNotFoundError, ValueError, LookupError):
        return None
    return path.read_text(encoding="utf-8") if path.is_file() else None


def _enum(target: type[_E], name: str, fallback: _E) -> _E:
    return target.__members__.get(name, fallback)


def qos_to_bag(profile: QoSProfile) -> Qos:
    """rosbags ``Qos`` of an rclpy profile (e.g. a discovered publisher's)."""
    return Qos(
        _enum(QosHistory, profile.history.name, QosHistory.UNKNOWN),
        int(profile.depth),
        _enum(QosReliability, profile.reliability.name, QosReliability.UNKNOWN),
        _enum(QosDurability, profile.durability.name, QosDurability.UNKNOWN),
        time_from_ns(profile.deadline.nanoseconds),
        time_from_ns(profile.lifespan.nanoseconds),
        _enum(QosLiveliness, profile.liveliness.name, QosLiveliness.UNKNOWN),
        time_from_ns(profile.liveliness_lease_duration.nanoseconds),
        bool(profile.avoid_ros_namespace_conventions),
    )


def qos_from_bag(qos: Qos) -> QoSProfile:
    """rclpy profile of a rosbags ``Qos``; unknown policies fall back to system defaults."""
    depth = max(1, qos.depth)
    return QoSProfile(
        history=_enum(HistoryPolicy, qos.history.name, HistoryPolicy.KEEP_LAST),
        depth=depth,
        reliability=_enum(ReliabilityPolicy, qos.reliability.name, ReliabilityPolicy.RELIABLE),
        durability=_enum(DurabilityPolicy, qos.durability.name, DurabilityPolicy.VOLATILE),
        deadline=Duration(nanoseconds=time_to_ns(qos.deadline)),
        lifespan=Duration(nanoseconds=time_to_ns(qos.lifespan)),
        liveliness=_enum(LivelinessPolicy, qos.liveliness.name, LivelinessPolicy.SYSTEM_DEFAULT),
        liveliness_lease_duration=Duration(nanoseconds=time_to_ns(qos.liveliness_lease_duration)),
        avoid_ros_namespace_conventions=qos.avoid_ros_namespace_conventions,
    )
