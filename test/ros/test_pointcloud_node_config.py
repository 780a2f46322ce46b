"""config/pointcloud_node.yaml loads into the node (types, names) and matches camera.py."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.context import Context  # noqa: E402

from pioneer_push_predictor.camera import DEFAULT_MOUNT_XYZRPY  # noqa: E402
from pioneer_push_predictor.features import FeatureParams  # noqa: E402
from pioneer_push_predictor.ros.pointcloud_node import PointCloudNode  # noqa: E402

CONFIG = Path(__file__).resolve().parents[2] / "config" / "pointcloud_node.yaml"


def test_config_file_loads():
    context = Context()
    rclpy.init(args=["--ros-args", "--params-file", str(CONFIG)], context=context)
    try:
        node = PointCloudNode(context=context)
        np.testing.assert_allclose(node._mount.xyz_rpy, DEFAULT_MOUNT_XYZRPY)
        assert node._params == FeatureParams()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
