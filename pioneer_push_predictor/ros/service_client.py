"""Call a service once from a short-lived node (for the command line and tests)."""

from __future__ import annotations

import rclpy
from rclpy.node import Node


def call_service(srv_type, name: str, request, timeout: float, node: Node | None = None):
    """The response of ``name`` to ``request``, or None if nothing answered in ``timeout`` s.

    Uses ``node`` if given (it must not be spinning elsewhere), else a temporary node of the
    default context.
    """
    own = node is None
    if own:
        node = rclpy.create_node("pioneer_push_client")
    try:
        client = node.create_client(srv_type, name)
        if not client.wait_for_service(timeout_sec=timeout):
            return None
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
        return future.result() if future.done() else None
    finally:
        if own:
            node.destroy_node()
