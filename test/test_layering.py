"""The core imports no rclpy and no message packages (a pure core, a thin ROS layer)."""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import pioneer_push_predictor

ROS_MODULES = (
    "rclpy",
    "std_msgs",
    "geometry_msgs",
    "sensor_msgs",
    "nav_msgs",
    "visualization_msgs",
    "pioneer_push_predictor_interfaces",
)


def _core_modules() -> list[str]:
    names = []
    for info in pkgutil.walk_packages(pioneer_push_predictor.__path__, "pioneer_push_predictor."):
        if info.name.startswith("pioneer_push_predictor.ros"):
            continue
        names.append(info.name)
    return names


def test_core_imports_without_ros():
    modules = _core_modules()
    assert "pioneer_push_predictor.geometry.se3" in modules
    blocker = "; ".join(f"sys.modules[{m!r}] = None" for m in ROS_MODULES)
    imports = "; ".join(f"importlib.import_module({m!r})" for m in modules)
    code = f"import importlib, sys; {blocker}; {imports}"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
