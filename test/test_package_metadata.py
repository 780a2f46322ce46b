"""package.xml is valid for catkin_pkg and shares its version with the installed package."""

from __future__ import annotations

from importlib.metadata import version
from pathlib import Path

import pytest

catkin_pkg = pytest.importorskip("catkin_pkg.package")

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("path", [ROOT / "package.xml", ROOT / "interfaces" / "package.xml"])
def test_package_xml_validates(path):
    package = catkin_pkg.parse_package(str(path))
    package.validate()
    assert package.package_format == 3


def test_versions_agree():
    root = catkin_pkg.parse_package(str(ROOT / "package.xml"))
    interfaces = catkin_pkg.parse_package(str(ROOT / "interfaces" / "package.xml"))
    assert root.version == interfaces.version == version("pioneer_push_predictor")


def test_declared_dependencies_are_the_ones_used():
    package = catkin_pkg.parse_package(str(ROOT / "package.xml"))
    names = {d.name for d in package.exec_depends}
    for needed in (
        "rclpy",
        "geometry_msgs",
        "sensor_msgs",
        "nav_msgs",
        "visualization_msgs",
        "std_srvs",
        "pioneer_push_predictor_interfaces",
        "python3-numpy",
    ):
        assert needed in names


def test_interface_types_import():
    srv = pytest.importorskip("pioneer_push_predictor_interfaces.srv")
    fields = srv.PredictPush.Request.get_fields_and_field_types()
    assert list(fields) == [
        "link",
        "action",
        "duration",
        "num_env_contacts",
        "num_predictions",
        "use_link_pose",
        "link_pose",
        "use_object_pose",
        "object_pose",
        "predictor",
    ]
    response = srv.PredictPush.Response.get_fields_and_field_types()
    assert list(response) == [
        "status",
        "success",
        "message",
        "link",
        "predictor",
        "object_pose",
        "link_pose",
        "robot_pose",
        "predicted_object_poses",
        "predicted_motions",
        "log_likelihoods",
        "covariances",
        "compute_time",
    ]
    reset = srv.ResetWorld.Request.get_fields_and_field_types()
    fields = ["object", "object_pose", "robot_pose", "friction", "seed", "keep_object"]
    assert list(reset) == fields
