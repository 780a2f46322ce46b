"""The rclpy side of replay: publishers for a bag's topics and a paced playback loop.

Reusable from Python, step by step::

    with BagReader(path) as reader:
        pub = BagPublisher(node, reader.info.topics)
        pub.wait_for_subscribers(1.0)
        for stamp_ns, topic, msg in ros_messages(reader):   # rclpy messages
            ...                                             # inspect, change, drive a sim
            pub.publish(topic, msg)

or whole, with :func:`play` (what ``pioneer-push replay`` runs).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Collection, Iterator, Sequence
from dataclasses import dataclass, field, replace

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from pioneer_push_predictor.bags import (
    BagError,
    BagMessage,
    BagReader,
    TopicInfo,
    adapted_qos,
    pace,
)
from pioneer_push_predictor.ros.bag_bridge import message_class, qos_from_bag

CLOCK_TOPIC = "/clock"
#: Seconds between checks while waiting for discovery.
_POLL_S = 0.02
#: How long, at the end, the publishers may take to have every message acknowledged.
FLUSH_TIMEOUT_S = 5.0


@dataclass(frozen=True)
class PlayOptions:
    """How to play a bag.

    ``rate`` scales time (2.0 = twice as fast); ``loop`` replays until stopped;
    ``topics`` None means all; ``start_offset_s`` skips the bag's first seconds;
    ``discovery_wait_s`` is the longest wait for subscribers to match before the first
    message; ``clock_hz`` > 0 publishes ``/clock`` (bag time) at that rate.
    """

    rate: float = 1.0
    loop: bool = False
    topics: tuple[str, ...] | None = None
    start_offset_s: float = 0.0
    discovery_wait_s: float = 1.0
    clock_hz: float = 0.0

    def __post_init__(self) -> None:
        if not self.rate > 0:
            msg = f"the replay rate must be > 0, got {self.rate}"
            raise BagError(msg)
        if self.start_offset_s < 0:
            msg = f"the start offset must be >= 0 s, got {self.start_offset_s}"
            raise BagError(msg)
        if self.discovery_wait_s < 0:
            msg = f"the discovery wait must be >= 0 s, got {self.discovery_wait_s}"
            raise BagError(msg)
        if self.clock_hz < 0:
            msg = f"the clock rate must be >= 0 Hz, got {self.clock_hz}"
            raise BagError(msg)


@dataclass(frozen=True)
class PlayStats:
    """What :func:`play` did: messages published per topic, loops, wall time (s), and the
    topics skipped because they cannot be published here (``{topic: reason}``)."""

    published: dict[str, int]
    loops: int
    wall_time_s: float
    skipped: dict[str, str] = field(default_factory=dict)

    @property
    def total(self) -> int:
        return sum(self.published.values())


def playable_topics(
    reader: BagReader, names: Collection[str] | None = None
) -> tuple[list[TopicInfo], dict[str, str]]:
    """The topics (of ``names``, default all) that can be published here, and
    ``{topic: why not}`` for the others: the message type's Python package is not
    installed, or the bag's serialization is not CDR.

    Raises:
        BagError: a named topic is not in the bag.
    """
    selected = reader.info.topics if names is None else [reader.info.topic(n) for n in names]
    ok: list[TopicInfo] = []
    skipped: dict[str, str] = {}
    for t in selected:
        if t.serialization_format != "cdr":
            skipped[t.name] = f"serialization format {t.serialization_format!r} is not CDR"
            continue
        try:
            message_class(t.msgtype)
        except BagError as err:
            skipped[t.name] = str(err)
            continue
        ok.append(t)
    return ok, skipped


def skipped_line(reader: BagReader, topic: str, reason: str) -> str:
    """One line: ``topic`` (its type) is not replayed, and why."""
    return f"not replaying {topic} ({reader.info.topic(topic).msgtype}): {reason}"


def ros_messages(
    reader: BagReader,
    topics: Collection[str] | None = None,
    start_offset_ns: int = 0,
) -> Iterator[tuple[int, str, object]]:
    """``(receive time ns, topic, rclpy message)`` for each message, in time order.

    Raises:
        BagError: a type is not installed, the bytes do not decode, or the bag is damaged.
    """
    classes: dict[str, type] = {}
    for message in reader.messages(topics, start_offset_ns):
        cls = classes.get(message.msgtype)
        if cls is None:
            cls = classes[message.msgtype] = message_class(message.msgtype)
        try:
            msg = deserialize_message(message.data, cls)
        except Exception as err:  # rclpy raises plain exceptions from C for bad CDR
            text = f"a {message.msgtype} message on {message.topic} does not decode: {err}"
            raise BagError(text) from err
        yield message.timestamp_ns, message.topic, msg


class BagPublisher:
    """One publisher per bag topic, each with a QoS compatible with the recorded offers.

    Every topic's type is checked first: nothing is created when one is unknown.

    Raises:
        BagError: a topic's message type is not installed here.
    """

    def __init__(self, node: Node, topics: Sequence[TopicInfo], *, clock: bool = False) -> None:
        self.node = node
        classes = {t.name: message_class(t.msgtype) for t in topics}
        self.publishers = {
            t.name: node.create_publisher(
                classes[t.name], t.name, qos_from_bag(adapted_qos(t.offered_qos))
            )
            for t in topics
        }
        self.published = dict.fromkeys(self.publishers, 0)
        self._clock_pub = None
        if clock:
            from rosgraph_msgs.msg import Clock

            qos = QoSProfile(
                depth=1,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.VOLATILE,
            )
            self._clock_msg = Clock()
            self._clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, qos)

    def wait_for_subscribers(self, timeout_s: float) -> bool:
        """Wait until every subscriber the graph knows per topic is matched (≤ ``timeout_s``).

        Returns at once when each topic has at least one matched subscriber and no
        unmatched one is known; else after ``timeout_s``. True when all were matched.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            if all(self._matched(topic) for topic in self.publishers):
                return True
            if time.monotonic() >= deadline:
                return False
            time.sleep(_POLL_S)

    def _matched(self, topic: str) -> bool:
        matched = self.publishers[topic].get_subscription_count()
        return matched >= 1 and matched >= self.node.count_subscribers(topic)

    def publish(self, topic: str, message: object | bytes) -> None:
        """Publish an rclpy message, or serialized CDR bytes as recorded, on ``topic``."""
        self.publishers[topic].publish(message)
        self.published[topic] += 1

    def publish_recorded(self, message: BagMessage) -> None:
        """Publish a recorded message's bytes unchanged (no deserialize round trip)."""
        self.publish(message.topic, message.data)

    def publish_clock(self, stamp_ns: int) -> None:
        """Publish ``/clock`` = ``stamp_ns`` (when created with ``clock=True``)."""
        if self._clock_pub is None:
            return
        self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = divmod(stamp_ns, 10**9)
        self._clock_pub.publish(self._clock_msg)

    def flush(self, timeout_s: float = FLUSH_TIMEOUT_S) -> bool:
        """Wait until reliable subscribers acknowledged everything published."""
        timeout = Duration(nanoseconds=int(timeout_s * 1e9))
        return all(p.wait_for_all_acked(timeout) for p in self.publishers.values())

    def destroy(self) -> None:
        for publisher in self.publishers.values():
            self.node.destroy_publisher(publisher)
        if self._clock_pub is not None:
            self.node.destroy_publisher(self._clock_pub)


def play(
    node: Node,
    reader: BagReader,
    options: PlayOptions = PlayOptions(),
    stop: threading.Event | None = None,
    warn: Callable[[str], None] | None = None,
) -> PlayStats:
    """Publish the bag's messages with their original timing scaled by ``options.rate``.

    Topics that cannot be published here (:func:`playable_topics`) are skipped, each
    reported once through ``warn`` (default: the node's logger); the others play.
    Returns after the last message (after ``stop`` is set, with ``loop``), when every
    reliable subscriber acknowledged what was sent (at most :data:`FLUSH_TIMEOUT_S`).

    Raises:
        BagError: an unknown topic name, no topic that can be published, or a damaged
            bag (possibly mid-way).
    """
    stop = stop if stop is not None else threading.Event()
    selected, skipped = playable_topics(reader, options.topics)
    for topic, reason in skipped.items():
        (warn or node.get_logger().warning)(skipped_line(reader, topic, reason))
    if not selected and skipped:
        lines = "; ".join(f"{t} ({reader.info.topic(t).msgtype}): {r}" for t, r in skipped.items())
        msg = f"no topic of bag {reader.path} can be replayed here: {lines}"
        raise BagError(msg)
    names = [t.name for t in selected]
    publisher = BagPublisher(node, selected, clock=options.clock_hz > 0)
    pacing: dict = {"should_stop": stop.is_set, "sleep": stop.wait}
    if options.clock_hz > 0:
        pacing.update(tick=publisher.publish_clock, tick_period_s=1.0 / options.clock_hz)
    start = time.monotonic()
    loops = 0
    try:
        publisher.wait_for_subscribers(options.discovery_wait_s)
        offset_ns = int(options.start_offset_s * 1e9)
        while not stop.is_set():
            for message in pace(reader.messages(names, offset_ns), options.rate, **pacing):
                publisher.publish_recorded(message)
            loops += 1
            if not options.loop:
                break
        publisher.flush()
        return PlayStats(dict(publisher.published), loops, time.monotonic() - start, skipped)
    finally:
        publisher.destroy()


@dataclass(frozen=True)
class ReplayResult:
    """What :func:`replay_bag` did: the playback's :class:`PlayStats`, the topics not
    replayed (``{topic: why}``), and whether the bag holds fewer messages than its
    ``metadata.yaml`` declares (then the replay is not a clean one)."""

    stats: PlayStats
    skipped: dict[str, str]
    missing_messages: bool


def replay_bag(
    path: str,
    options: PlayOptions,
    stop: threading.Event,
    warn: Callable[[str], None],
    say: Callable[[str], None],
) -> ReplayResult:
    """``pioneer-push replay BAG``: open the bag, check which topics can be published here
    (each one that cannot is reported through ``warn``), ``say`` what will play, then
    :func:`play` it from a node of its own rclpy context (signal handlers are the
    caller's: set ``stop`` to end a loop).

    Raises:
        BagError: the bag cannot be read, or none of its topics can be replayed here.
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from pioneer_push_predictor.ros.dds import use_large_message_profile

    context = rclpy.Context()
    try:
        with BagReader(path, warn=warn) as reader:
            info = reader.info
            selected, skipped = playable_topics(reader, options.topics)  # before any DDS
            if skipped and not selected:
                why = "; ".join(f"{t} ({info.topic(t).msgtype}): {r}" for t, r in skipped.items())
                msg = f"no topic of {path} can be replayed here: {why}"
                raise BagError(msg)
            for topic, reason in skipped.items():
                warn(skipped_line(reader, topic, reason))
            count = sum(t.count for t in selected)
            say(
                f"{path}: {count} messages on {len(selected)} topics, "
                f"{info.duration_ns / 1e9:.2f} s, at rate {options.rate:g}"
            )
            options = replace(options, topics=tuple(t.name for t in selected))
            use_large_message_profile()
            rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
            node = rclpy.create_node("bag_player", context=context)
            try:
                stats = play(node, reader, options, stop)
            finally:
                node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    return ReplayResult(stats, skipped, bool(info.missing_messages))
