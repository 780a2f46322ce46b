"""Topic-name options shared by the commands that read or record pushes (``record
--pushes``, ``train --bags``, ``replay --with-driver``): robots' drivers name their topics
differently (ros2aria: ``odom``; p2os-derived drivers and the RosAria port: ``pose``)."""

from __future__ import annotations

import argparse

CMD_VEL = "/cmd_vel"
ODOM = "/odom"
CLOUD = "/camera/depth/points"


def add_topic_arguments(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    parser.add_argument(
        "--cmd-vel-topic",
        default=CMD_VEL,
        metavar="TOPIC",
        help=f"velocity commands, Twist or TwistStamped (default {CMD_VEL})",
    )
    parser.add_argument(
        "--odom-topic",
        default=ODOM,
        metavar="TOPIC",
        help=f"odometry, nav_msgs/Odometry (default {ODOM}; p2os, RosAria port: /pose)",
    )
    parser.add_argument(
        "--cloud-topic",
        default=CLOUD,
        metavar="TOPIC",
        help=f"depth camera cloud, sensor_msgs/PointCloud2 (default {CLOUD})",
    )


def absolute(topic: str) -> str:
    """Bags store absolute names: ``pose`` is ``/pose``."""
    return topic if topic.startswith("/") else f"/{topic}"


def push_topics(args: argparse.Namespace):
    """The :class:`~pioneer_push_predictor.bags.pushes.PushTopics` the options name."""
    from pioneer_push_predictor.bags.pushes import PushTopics

    return PushTopics(
        cmd_vel=absolute(args.cmd_vel_topic),
        odom=absolute(args.odom_topic),
        cloud=absolute(args.cloud_topic),
    )
