"""The rclpy side of recording: a node that subscribes raw and writes a :class:`BagWriter`.

Topics are discovered from the graph (all, or a given list) and re-discovered
periodically, so topics appearing later are recorded too. Each is subscribed with a
profile compatible with its publishers' offered QoS, ``raw=True``: the CDR bytes go
into the bag without a deserialize round trip, stamped with the node's clock.
The bag is flushed every :data:`FLUSH_PERIOD_S`, so a recorder killed without closing it
(SIGKILL, power loss) leaves a file whose messages up to the last flush ``bag-recover``
gets back.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Collection

from rclpy.node import Node

from pioneer_push_predictor.bags import BagError, BagWriter, adapted_qos
from pioneer_push_predictor.ros.bag_bridge import message_class, qos_from_bag, qos_to_bag

#: Seconds between graph scans for new topics.
DISCOVERY_PERIOD_S = 0.2
#: Seconds between two flushes of the bag (:meth:`BagWriter.flush`): a recorder killed
#: without a chance to close the bag loses at most about this much.
FLUSH_PERIOD_S = 1.0
#: Topics every node has; recorded only when asked for by name.
NOISE_TOPICS = frozenset({"/rosout", "/parameter_events"})


class BagRecorder(Node):
    """Records topics into ``writer``; the caller owns the writer and closes it.

    ``topics=None`` records every topic (except :data:`NOISE_TOPICS` and hidden ones).
    A topic whose type is unknown or ambiguous is reported once and skipped; the node
    never dies on it.
    """

    def __init__(
        self,
        writer: BagWriter,
        topics: Collection[str] | None = None,
        *,
        discovery_period_s: float = DISCOVERY_PERIOD_S,
        flush_period_s: float = FLUSH_PERIOD_S,
        node_name: str = "bag_recorder",
        **node_kwargs,
    ) -> None:
        super().__init__(node_name, **node_kwargs)
        self.writer = writer
        self._wanted = None if topics is None else {self._absolute(t) for t in topics}
        self._subscriptions_by_topic: dict[str, object] = {}
        self._refused: set[str] = set()
        self.discover()
        self._timer = self.create_timer(discovery_period_s, self.discover)
        self._flush_timer = self.create_timer(flush_period_s, self._flush)

    def _absolute(self, topic: str) -> str:
        return topic if topic.startswith("/") else f"/{topic}"

    @property
    def recorded_topics(self) -> tuple[str, ...]:
        return tuple(self._subscriptions_by_topic)

    def discover(self) -> None:
        """Subscribe to every wanted topic that has appeared and has publishers."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subscriptions_by_topic or topic in self._refused:
                continue
            if self._wanted is not None:
                if topic not in self._wanted:
                    continue
            elif topic in NOISE_TOPICS or any(p.startswith("_") for p in topic.split("/")):
                continue
            if len(types) != 1:
                self._refuse(topic, f"it has several types ({', '.join(types)})")
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue  # a subscriber only; wait for a publisher and its QoS
            self._subscribe(topic, types[0], [qos_to_bag(p.qos_profile) for p in publishers])

    def _subscribe(self, topic: str, msgtype: str, offered: list) -> None:
        try:
            cls = message_class(msgtype)
            self.writer.add_topic(topic, msgtype, offered)
        except BagError as err:
            self._refuse(topic, str(err))
            return
        qos = qos_from_bag(adapted_qos(offered))
        self._subscriptions_by_topic[topic] = self.create_subscription(
            cls, topic, self._callback(topic), qos, raw=True
        )
        self.get_logger().info(f"recording {topic} ({msgtype}, {qos.reliability.name.lower()})")

    def drain(self, executor, idle_s: float = 0.05) -> None:
        """Stop discovering and write what is already queued: spin until ``idle_s`` passes
        without a message. Messages acknowledged to a publisher but not yet taken from the
        middleware are in the bag after this. The timers stop first: a flush (or a scan)
        taking a spin would look like an idle middleware and end the drain early."""
        self._timer.cancel()
        self._flush_timer.cancel()
        # Idle means idle_s of time without a message, not one spin without one: a spin may
        # wake for something else (the executor's own guard condition after the cancels)
        # and run no callback, and a drain that ended there kept 0 of 500 queued messages
        # (a full test run beside another one, load average > 10).
        written = sum(self.writer.counts.values())
        last = time.monotonic()
        while time.monotonic() - last < idle_s:
            executor.spin_once(timeout_sec=idle_s)
            now = sum(self.writer.counts.values())
            if now != written:
                written, last = now, time.monotonic()

    def _flush(self) -> None:
        try:
            self.writer.flush()
        except BagError as err:
            self.get_logger().error(str(err), throttle_duration_sec=10.0)

    def _refuse(self, topic: str, reason: str) -> None:
        self._refused.add(topic)
        self.get_logger().error(f"not recording {topic}: {reason}")

    def _callback(self, topic: str):
        clock = self.get_clock()

        def write(data: bytes) -> None:
            try:
                self.writer.write(topic, clock.now().nanoseconds, data)
            except BagError as err:  # closed while a last message was in flight
                self.get_logger().warning(f"dropped a message on {topic}: {err}")

        return write


#: Seconds per spin step of :func:`record_until`: how quickly a stop is noticed.
SPIN_STEP_S = 0.05


def record_until(
    writer: BagWriter,
    topics: Collection[str] | None,
    stop: threading.Event,
    discovery_period_s: float = DISCOVERY_PERIOD_S,
    started: Callable[[], None] | None = None,
) -> dict[str, int]:
    """Record ``topics`` (None: every topic) into ``writer`` until ``stop`` is set, then
    take what is still queued and close the writer; returns the messages written per topic.

    rclpy runs in its own context (signal handlers left to the caller); ``started()`` is
    called once the recorder node exists.
    """
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    from pioneer_push_predictor.ros.dds import use_large_message_profile

    context = rclpy.Context()
    try:
        use_large_message_profile()
        rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
        node = BagRecorder(writer, topics, discovery_period_s=discovery_period_s, context=context)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        if started is not None:
            started()
        while not stop.is_set():
            executor.spin_once(timeout_sec=SPIN_STEP_S)
        node.drain(executor, SPIN_STEP_S)
        executor.remove_node(node)
        node.destroy_node()
    finally:
        writer.close()
        rclpy.try_shutdown(context=context)
    return dict(writer.counts)
