"""Test-wide set-up: isolate DDS traffic of this test run from everything else.

ROS_DOMAIN_ID is derived from the process id, so parallel runs on one machine do not see
each other, and discovery is limited to this host.
"""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RCUTILS_LOGGING_BUFFERED_STREAM", "0")


class RosHarness:
    """Nodes added here are spun by one multi-threaded executor in a background thread
    (the package's :class:`~pioneer_push_predictor.ros.spin.Spinner`), and destroyed at the
    end of the test."""

    def __init__(self, context) -> None:
        from pioneer_push_predictor.ros.spin import Spinner

        self.context = context
        self._spinner = Spinner(context, threads=4)
        self._nodes = []

    def add(self, node):
        self._nodes.append(node)
        return self._spinner.add(node)

    def close(self) -> None:
        self._spinner.stop()
        for node in self._nodes:
            node.destroy_node()


@pytest.fixture
def ros() -> Iterator[RosHarness]:
    """A fresh rclpy context; nodes given to ``ros.add`` spin until the test ends."""
    rclpy = pytest.importorskip("rclpy")
    context = rclpy.context.Context()
    rclpy.init(context=context)
    harness = RosHarness(context)
    try:
        yield harness
    finally:
        harness.close()
        rclpy.shutdown(context=context)


def _large_messages() -> None:
    # As every node's main() does: a shared-memory segment that fits a Kinect cloud.
    from pioneer_push_predictor.ros.dds import use_large_message_profile

    use_large_message_profile()


_large_messages()


@pytest.fixture(scope="session")
def small_model_file(tmp_path_factory):
    """A small model trained in the MuJoCo world (test/mujoco_model.py), saved once."""
    from mujoco_model import train_small_model

    from pioneer_push_predictor.learning import save_model

    path = tmp_path_factory.mktemp("model") / "small.npz"
    save_model(train_small_model(), path)
    return path


@pytest.fixture(scope="session")
def tiny_set(tmp_path_factory):
    """A tiny query-density training set (test/tiny_training.py), made once per session."""
    from tiny_training import TINY_PLAN, TINY_SEED

    from pioneer_push_predictor.experiments import make_push_set, save_push_set

    path = tmp_path_factory.mktemp("data") / "tiny.npz"
    save_push_set(make_push_set(TINY_PLAN, seed=TINY_SEED), path, TINY_PLAN, TINY_SEED)
    return path


@pytest.fixture(scope="session")
def tiny_action_set(tmp_path_factory):
    """The tiny training set over the action range (test/tiny_training.py), made once."""
    from tiny_training import TINY_ACTION_PLAN, TINY_SEED

    from pioneer_push_predictor.experiments import make_push_set, save_push_set

    path = tmp_path_factory.mktemp("data") / "tiny_actions.npz"
    save_push_set(make_push_set(TINY_ACTION_PLAN, seed=TINY_SEED), path, TINY_ACTION_PLAN,
                  TINY_SEED)  # fmt: skip
    return path


@pytest.fixture(scope="session")
def tiny_model(tiny_set, tmp_path_factory):
    """A model trained on ``tiny_set`` (3 environment frames per push), saved once."""
    from pioneer_push_predictor.experiments import load_push_set
    from pioneer_push_predictor.learning import ModelSettings, MotionSettings, save_model
    from pioneer_push_predictor.training import train_from_push_set

    settings = ModelSettings(motion=MotionSettings(oe_frames_per_push=3))
    model = train_from_push_set(load_push_set(tiny_set), None, 0, settings)
    path = tmp_path_factory.mktemp("model") / "tiny_model.npz"
    save_model(model, path)
    return path
