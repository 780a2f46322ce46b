"""The one way this package's nodes run as executables (``main()`` of each node module)."""

from __future__ import annotations

from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node

from pioneer_push_predictor.ros.dds import use_large_message_profile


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
