"""The one way this package's nodes run as executables (``main()`` of each node module).

SIGINT and SIGTERM are handled here, not by rclpy: rclpy's own handler only wakes executors
that already exist, so a signal that arrives while a node is still being built (loading a
model, compiling a MuJoCo world: seconds on a busy machine) was lost and the node ran on
until SIGKILL. Here a signal sets a flag that the spin loop checks every
:data:`SPIN_STEP_S`, whenever it arrived. On the way out, callbacks still running finish
(for up to :data:`STOP_WAIT_S`) before the node is destroyed. Each node keeps its resident
memory flat (:func:`~pioneer_push_predictor.ros.memory.keep_resident_size_flat`).
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from pioneer_push_predictor.ros.dds import use_large_message_profile
from pioneer_push_predictor.ros.memory import keep_resident_size_flat

#: Seconds between two checks of the stop flag while spinning.
SPIN_STEP_S = 0.1
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: Longest wait (s) for callbacks still running when the node stops.
STOP_WAIT_S = 3.0
#: Seconds between two looks at those callbacks.
STOP_POLL_S = 0.01


def spin_node(make_node: Callable[[], Node], args: list[str] | None, threads: int) -> None:
    """Init rclpy (with the large-message DDS profile), spin the node on a multi-threaded
    executor until SIGINT/SIGTERM or shutdown, then clean up as Jazzy wants
    (``try_shutdown``)."""
    use_large_message_profile()
    keep_resident_size_flat()
    stop = threading.Event()
    for signum in STOP_SIGNALS:
        signal.signal(signum, lambda *_: stop.set())
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = executor = None
    try:
        node = make_node()
        executor = MultiThreadedExecutor(num_threads=threads)
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_STEP_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if executor is not None:
            _wait_for_running_callbacks(executor)  # before shutdown destroys its guard
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.utilities.try_shutdown()


def _wait_for_running_callbacks(executor: MultiThreadedExecutor) -> None:
    """Let callbacks still running in the executor's threads finish, for at most
    :data:`STOP_WAIT_S` (rclpy's ``shutdown`` waits for none: it destroys the executor's guard
    condition and the caller then the node under them, and they fail with "cannot use
    Destroyable because destruction was requested"). Nothing new is dispatched: the spin
    loop has ended."""
    # rclpy's handlers are ``rclpy.task.Task`` objects (no ``concurrent.futures`` waiting):
    # poll them.
    running = [f for f in getattr(executor, "_futures", []) if hasattr(f, "done")]
    deadline = time.monotonic() + STOP_WAIT_S
    while any(not (f.done() or f.cancelled()) for f in running) and time.monotonic() < deadline:
        time.sleep(STOP_POLL_S)
