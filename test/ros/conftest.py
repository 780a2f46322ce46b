"""Fixtures for tests over real DDS: a fresh context and a spinning executor per test."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.context import Context  # noqa: E402
from rclpy.executors import MultiThreadedExecutor  # noqa: E402


class RosHarness:
    """Nodes added here are spun by one executor in a background thread."""

    def __init__(self, context: Context) -> None:
        self.context = context
        self.executor = MultiThreadedExecutor(num_threads=4, context=context)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._nodes = []

    def _spin(self) -> None:
        try:
            self.executor.spin()
        except rclpy.executors.ExternalShutdownException:
            pass

    def add(self, node):
        self._nodes.append(node)
        self.executor.add_node(node)
        if not self._thread.is_alive():
            self._thread.start()
        return node

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=5.0)
        if self._thread.is_alive():
            self._thread.join(timeout=5.0)
        for node in self._nodes:
            node.destroy_node()


@pytest.fixture
def ros() -> Iterator[RosHarness]:
    context = Context()
    rclpy.init(context=context)
    harness = RosHarness(context)
    try:
        yield harness
    finally:
        harness.close()
        rclpy.shutdown(context=context)
