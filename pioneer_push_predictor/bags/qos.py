"""QoS profiles in bags: what publishers offered, and what to subscribe or publish with.

Profiles are rosbags :class:`~rosbags.interfaces.Qos` records (times as ``QosTime(sec,
nsec)``), the form rosbag2 writes into ``offered_qos_profiles``. The choice of one
profile from several offered ones follows ``ros2 bag``: reliable only if every
publisher is reliable, transient-local only if every publisher is.
"""

from __future__ import annotations

from collections.abc import Sequence

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

NS_PER_S = 1_000_000_000
#: rmw's "infinite" duration (``RMW_DURATION_INFINITE``), in nanoseconds.
INFINITE_NS = 2**63 - 1
#: Queue depth of recorder subscriptions and player publishers: deep enough that a
#: burst is buffered rather than dropped.
QUEUE_DEPTH = 1000

INFINITE_TIME = QosTime(INFINITE_NS // NS_PER_S, INFINITE_NS % NS_PER_S)
_ZERO = QosTime(0, 0)
#: Legacy rosbag2 (v4–v8) spelling of infinity: ``{sec: 2**31 - 1, nsec: 2**32 - 1}``.
_LEGACY_INFINITE = QosTime(2**31 - 1, 2**32 - 1)

DEFAULT_QOS = Qos(
    QosHistory.KEEP_LAST,
    QUEUE_DEPTH,
    QosReliability.RELIABLE,
    QosDurability.VOLATILE,
    _ZERO,
    _ZERO,
    QosLiveliness.SYSTEM_DEFAULT,
    _ZERO,
    False,
)


def time_from_ns(ns: int) -> QosTime:
    """``QosTime`` of a duration in nanoseconds (rmw infinity kept as infinity)."""
    if ns >= INFINITE_NS:
        return INFINITE_TIME
    return QosTime(ns // NS_PER_S, ns % NS_PER_S)


def time_to_ns(t: QosTime) -> int:
    """Nanoseconds of a ``QosTime``; both spellings of infinity give :data:`INFINITE_NS`."""
    if t == _LEGACY_INFINITE:
        return INFINITE_NS
    return min(INFINITE_NS, t.sec * NS_PER_S + t.nsec)


def adapted_qos(offered: Sequence[Qos], depth: int = QUEUE_DEPTH) -> Qos:
    """One profile compatible with every offered one, for a subscriber or a re-publisher.

    Reliability and durability are the weakest of the offered ones (so a best-effort
    camera is still heard); history is KEEP_LAST ``depth``. No profiles: reliable,
    volatile (:data:`DEFAULT_QOS`).
    """
    if not offered:
        return DEFAULT_QOS._replace(depth=depth)
    reliable = all(q.reliability == QosReliability.RELIABLE for q in offered)
    transient = all(q.durability == QosDurability.TRANSIENT_LOCAL for q in offered)
    return DEFAULT_QOS._replace(
        depth=depth,
        reliability=QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
        durability=QosDurability.TRANSIENT_LOCAL if transient else QosDurability.VOLATILE,
    )


def _seconds(t: QosTime) -> float | None:
    ns = time_to_ns(t)
    return None if ns >= INFINITE_NS else ns / NS_PER_S


def qos_to_dict(q: Qos) -> dict:
    """A JSON-friendly profile: policies as lower-case names, durations in seconds (None:
    infinite; rosbag2's legacy and current spellings of infinity both)."""
    return {
        "history": q.history.name.lower(),
        "depth": int(q.depth),
        "reliability": q.reliability.name.lower(),
        "durability": q.durability.name.lower(),
        "deadline": _seconds(q.deadline),
        "lifespan": _seconds(q.lifespan),
        "liveliness": q.liveliness.name.lower(),
        "liveliness_lease_duration": _seconds(q.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(q.avoid_ros_namespace_conventions),
    }


def describe_qos(offered: Sequence[Qos]) -> str:
    """One short line for offered profiles: the first one's reliability, durability and
    history, and how many publishers offered profiles ("—" for none)."""
    if not offered:
        return "—"
    q = offered[0]
    history = q.history.name.lower().replace("_", " ")
    depth = f" {q.depth}" if q.history == QosHistory.KEEP_LAST else ""
    text = (
        f"{q.reliability.name.lower().replace('_', ' ')}, "
        f"{q.durability.name.lower().replace('_', ' ')}, {history}{depth}"
    )
    if len(offered) > 1:
        text += f" (+{len(offered) - 1} more publisher{'s' if len(offered) > 2 else ''})"
    return text
