"""``pioneer-push bringup``: run the node chain until Ctrl-C (the role of ``ros2 launch``).

Starts ``fake_pioneer_driver`` (unless ``--no-driver``: then a real Pioneer driver must
publish ``/odom`` and the Kinect ``/camera/depth/points``), ``pointcloud_node``,
``predictor_node`` and ``push_executor`` (the ``execute_push`` action) as child processes,
each with every file of ``config/`` as ``--params-file`` (a file's ``/**:`` section is
shared, ``<node>:`` sections are each node's). On SIGINT/SIGTERM every node gets SIGINT,
then SIGTERM, then SIGKILL after ``--grace`` seconds each. If one node dies, the others are
stopped and the exit code says so.
"""

from __future__ import annotations

import argparse
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

#: (node name, module with main()) in start order.
NODES = (
    ("fake_pioneer_driver", "pioneer_push_predictor.ros.fake_pioneer_driver"),
    ("pointcloud_node", "pioneer_push_predictor.ros.pointcloud_node"),
    ("predictor_node", "pioneer_push_predictor.ros.predictor_node"),
    ("push_executor", "pioneer_push_predictor.ros.push_executor"),
)
POLL_S = 0.2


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


@dataclass
class Child:
    name: str
    process: subprocess.Popen


def node_command(module: str, params_files: list[Path], extra: list[str]) -> list[str]:
    """The argv that runs one node's ``main()`` in a fresh interpreter."""
    cmd = [sys.executable, "-c", f"import sys; from {module} import main; sys.exit(main())"]
    cmd += ["--ros-args"]
    for path in params_files:
        cmd += ["--params-file", str(path)]
    return cmd + extra


def start_chain(
    params: list[Path],
    *,
    driver: bool = True,
    model: Path | None = None,
    node_args: dict[str, dict[str, str]] | None = None,
    output=None,
    announce: bool = True,
) -> list[Child]:
    """Start the nodes as child processes (own sessions); ``node_args``: parameters per node
    name (``{"fake_pioneer_driver": {"camera_rate": "0.0"}}``), given as
    ``-p <node>:<name>:=<value>`` (node-qualified, so they win over the config files'
    ``<node>:`` sections); ``output``: a file for their stdout and stderr (default:
    inherited)."""
    from pioneer_push_predictor.ros.dds import use_large_message_profile

    use_large_message_profile()  # the children inherit it (see ros/dds.py)
    children: list[Child] = []
    for name, module in NODES:
        if not driver and name == "fake_pioneer_driver":
            continue
        values = dict((node_args or {}).get(name, {}))
        if name == "predictor_node" and model is not None:
            values["model_path"] = str(model)
        extra = []
        for key, value in values.items():
            extra += ["-p", f"{name}:{key}:={value}"]
        if announce:
            print(f"bringup: starting {name}", flush=True)
        # Own process group: the terminal's Ctrl-C reaches us, and we stop the children.
        process = subprocess.Popen(
            node_command(module, params, extra),
            start_new_session=True,
            stdout=output,
            stderr=subprocess.STDOUT if output is not None else None,
        )
        children.append(Child(name, process))
    return children


def run(args: argparse.Namespace) -> int:
    from pioneer_push_predictor.config import config_files

    params = [*config_files(), *args.params_file]
    for path in args.params_file:
        if not path.is_file():
            print(f"bringup: parameter file {path} does not exist", file=sys.stderr)
            return 2
    if args.model is not None and not args.model.is_file():
        print(f"bringup: model file {args.model} does not exist", file=sys.stderr)
        return 2
    stop = {"signal": None}

    def on_signal(signum, _frame):
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)

    children = start_chain(params, driver=not args.no_driver, model=args.model)
    print("bringup: running; Ctrl-C stops every node", flush=True)

    exit_code = 0
    while stop["signal"] is None:
        dead = [c for c in children if c.process.poll() is not None]
        if dead:
            for c in dead:
                print(f"bringup: {c.name} exited with {c.process.returncode}", file=sys.stderr)
            exit_code = 1
            break
        time.sleep(POLL_S)
    stop_chain(children, args.grace)
    print("bringup: all nodes stopped", flush=True)
    return exit_code


def stop_chain(children: list[Child], grace: float) -> None:
    """SIGINT, then SIGTERM, then SIGKILL, each given ``grace`` s, until every child exited."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        alive = [c for c in children if c.process.poll() is None]
        if not alive:
            return
        for c in alive:
            try:
                c.process.send_signal(sig)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + grace
        for c in alive:
            remaining = max(0.0, deadline - time.monotonic())
            try:
                c.process.wait(timeout=remaining)
            except subprocess.TimeoutExpired:
                pass
