"""``pioneer-push bringup``: run the node chain until Ctrl-C (the role of ``ros2 launch``).

Starts ``fake_pioneer_driver`` (unless ``--no-driver``: then a real Pioneer driver must
publish ``/odom`` and the Kinect ``/camera/depth/points``), ``pointcloud_node``,
``predictor_node`` and ``push_executor`` (the ``execute_push`` action) as child processes,
each with every file of ``config/`` as ``--params-file`` (a file's ``/**:`` section is
shared, ``<node>:`` sections are each node's). On SIGINT/SIGTERM every node gets SIGINT,
then SIGTERM, then SIGKILL after ``--grace`` seconds each. If one node dies, the others are
stopped and the exit code says so (:mod:`pioneer_push_predictor.ros.processes`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--no-driver",
        action="store_true",
        help="do not start the fake driver (a real Pioneer driver and camera run instead)",
    )
    parser.add_argument(
        "--params-file",
        action="append",
        default=[],
        type=Path,
        metavar="YAML",
        help="extra ROS parameter file for every node, after the shipped ones (repeatable)",
    )
    parser.add_argument(
        "--model", type=Path, help="model file for the predictor (default: the shipped one)"
    )
    parser.add_argument(
        "--grace", type=float, default=5.0, help="seconds each stop signal may take (default 5)"
    )


def run(args: argparse.Namespace) -> int:
    from pioneer_push_predictor.config import config_files
    from pioneer_push_predictor.ros.processes import run_chain

    for path in args.params_file:
        if not path.is_file():
            print(f"bringup: parameter file {path} does not exist", file=sys.stderr)
            return 2
    if args.model is not None and not args.model.is_file():
        print(f"bringup: model file {args.model} does not exist", file=sys.stderr)
        return 2
    return run_chain(
        [*config_files(), *args.params_file],
        driver=not args.no_driver,
        model=args.model,
        grace=args.grace,
        say=lambda line: print(f"bringup: {line}", flush=True),
        warn=lambda line: print(f"bringup: {line}", file=sys.stderr),
    )
