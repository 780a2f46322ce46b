"""How this package spins nodes: as an executable (:func:`spin_node`, the ``main()`` of each
node module) and in the background of a program or test (:class:`Spinner`)."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from types import TracebackType

import rclpy
from rclpy.context import Context
from rclpy.executors import (
    Executor,
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.node import Node

from pioneer_push_predictor.ros.dds import use_large_message_profile

#: Seconds per spin step of a :class:`Spinner`: how quickly a stop is noticed.
SPIN_STEP_S = 0.05
#: Longest wait for a spin thread (or a pool) to finish its callbacks when stopping (s).
STOP_TIMEOUT_S = 5.0
#: Poll period while waiting for a pool's callbacks (s).
POLL_S = 0.005


def spin_node(make_node: Callable[[], Node], args: list[str] | None, threads: int) -> None:
    """Init rclpy (with the large-message DDS profile), spin the node on a multi-threaded
    executor until Ctrl-C or shutdown, then clean up as Jazzy wants (``try_shutdown``)."""
    use_large_message_profile()
    rclpy.init(args=args)
    node = make_node()
    executor = MultiThreadedExecutor(num_threads=threads)
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.utilities.try_shutdown()


class Spinner:
    """Spins nodes on one executor in a background thread until :meth:`stop`.

    ``threads`` 1 (the default) uses a single-threaded executor: every callback runs in the
    spin thread, so once :meth:`stop` has joined it no callback is in flight and the nodes
    can be destroyed without a callback meeting a destroyed entity (which makes rclpy print
    "The following exception was never retrieved: cannot use Destroyable because
    destruction was requested"). ``threads`` > 1 uses a multi-threaded executor, for nodes
    whose callback groups must run side by side (``predictor_node``'s long service call
    beside its subscriptions); rclpy's ``shutdown()`` does not wait for its pool, so
    :meth:`stop` waits for the callbacks it handed out (at most :data:`STOP_TIMEOUT_S`).
    Give nodes that must not wait for each other's callbacks a spinner each.
    """

    def __init__(
        self, context: Context | None = None, nodes: Iterable[Node] = (), *, threads: int = 1
    ) -> None:
        self._context = context if context is not None else rclpy.utilities.get_default_context()
        self._executor: Executor = (
            SingleThreadedExecutor(context=self._context)
            if threads == 1
            else MultiThreadedExecutor(num_threads=threads, context=self._context)
        )
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, daemon=True, name="spinner")
        for node in nodes:
            self.add(node)
        self._thread.start()

    def add(self, node: Node) -> Node:
        """Spin ``node`` too (from now on); returns it."""
        self._executor.add_node(node)
        return node

    def _spin(self) -> None:
        try:
            while not self._stop.is_set() and self._context.ok():
                self._executor.spin_once(timeout_sec=SPIN_STEP_S)
        except ExternalShutdownException:
            pass

    def stop(self) -> None:
        """Stop spinning; returns when the spin thread has finished its callback (at most
        :data:`STOP_TIMEOUT_S`). The nodes stay; their owner destroys them."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=STOP_TIMEOUT_S)
        # A multi-threaded executor's pool may still run callbacks the spin thread handed
        # it, and its shutdown() does not wait for them (Jazzy): wait here, as long as a
        # join may take.
        deadline = time.monotonic() + STOP_TIMEOUT_S
        for task in list(getattr(self._executor, "_futures", ())):
            while not task.done() and time.monotonic() < deadline:
                time.sleep(POLL_S)
        self._executor.shutdown(timeout_sec=STOP_TIMEOUT_S)

    def __enter__(self) -> Spinner:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()
