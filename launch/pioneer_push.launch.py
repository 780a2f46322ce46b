"""Launch the node chain on a real ROS 2 install: ``ros2 launch pioneer_push_predictor
pioneer_push.launch.py [use_fake_driver:=false] [model_path:=/path/to/model.npz]``.

The same chain as ``pioneer-push bringup`` (which is what the PyPI-wheel set-up uses,
since ``launch`` is not on PyPI). Every file of the package's ``config/`` folder is given
to every node.
"""

from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "pioneer_push_predictor"


def generate_launch_description() -> LaunchDescription:
    config = sorted(
        str(p) for p in (Path(get_package_share_directory(PACKAGE)) / "config").glob("*.yaml")
    )
    use_fake_driver = LaunchConfiguration("use_fake_driver")
    model_path = LaunchConfiguration("model_path")
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "use_fake_driver",
                default_value="true",
                description="start the MuJoCo fake Pioneer driver (false: a real driver runs)",
            ),
            DeclareLaunchArgument(
                "model_path", default_value="", description="model file ('' = shipped model)"
            ),
            Node(
                package=PACKAGE,
                executable="fake_pioneer_driver",
                parameters=config,
                condition=IfCondition(use_fake_driver),
                output="screen",
            ),
            Node(
                package=PACKAGE, executable="pointcloud_node", parameters=config, output="screen"
            ),
            Node(
                package=PACKAGE,
                executable="predictor_node",
                parameters=[*config, {"model_path": model_path}],
                output="screen",
            ),
            Node(package=PACKAGE, executable="push_executor", parameters=config, output="screen"),
        ]
    )
