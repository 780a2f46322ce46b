"""The node chain as child processes (the role of ``ros2 launch``): start, watch, stop.

Each node (:data:`NODES`) runs its module's ``main()`` in a fresh interpreter with every
given parameter file as ``--params-file`` (a file's ``/**:`` section is shared,
``<node>:`` sections are each node's), in its own session so that a terminal's Ctrl-C
reaches only the parent, which then stops the children: SIGINT, then SIGTERM, then SIGKILL,
each given ``grace`` seconds. Each node runs with one compute thread
(:data:`NODE_THREAD_ENV`) unless the environment says otherwise.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING

if TYPE_CHECKING:
    from pioneer_push_predictor.ros.client import ChainClient

#: (node name, module with main()) in start order.
NODES = (
    ("fake_pioneer_driver", "pioneer_push_predictor.ros.fake_pioneer_driver"),
    ("pointcloud_node", "pioneer_push_predictor.ros.pointcloud_node"),
    ("predictor_node", "pioneer_push_predictor.ros.predictor_node"),
    ("push_executor", "pioneer_push_predictor.ros.push_executor"),
)
#: How often :func:`run_chain` looks at its children (s).
POLL_S = 0.2
#: Compute threads per node (OpenMP: open3d's normals and clustering; BLAS: numpy), unless
#: the caller's environment sets them. Each node is its own process on a machine with few
#: cores: a pool of worker threads per process oversubscribes them, and the idle workers
#: spin. With one thread, one shot's feature extraction took half the CPU (0.18 s instead
#: of 0.36 s on a loaded 2-core machine; docs/reliability.md).
NODE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


@dataclass(frozen=True)
class Child:
    """One node's process."""

    name: str
    process: subprocess.Popen


def node_command(module: str, params_files: list[Path], extra: list[str]) -> list[str]:
    """The argv that runs one node's ``main()`` in a fresh interpreter."""
    cmd = [sys.executable, "-c", f"import sys; from {module} import main; sys.exit(main())"]
    cmd += ["--ros-args"]
    for path in params_files:
        cmd += ["--params-file", str(path)]
    return cmd + extra


def node_environment(base: dict[str, str] | None = None) -> dict[str, str]:
    """The environment of a node process: ``base`` (default: this process's) with
    :data:`NODE_THREAD_ENV` for the variables it does not set."""
    env = dict(os.environ if base is None else base)
    for key, value in NODE_THREAD_ENV.items():
        env.setdefault(key, value)
    return env


def start_chain(
    params: list[Path],
    *,
    driver: bool = True,
    model: Path | None = None,
    node_args: dict[str, dict[str, str]] | None = None,
    output: IO[str] | None = None,
    say: Callable[[str], None] | None = None,
) -> list[Child]:
    """Start the nodes as child processes (own sessions); ``node_args``: parameters per node
    name (``{"fake_pioneer_driver": {"camera_rate": "0.0"}}``), given as
    ``-p <node>:<name>:=<value>`` (node-qualified, so they win over the config files'
    ``<node>:`` sections); ``output``: a file for their stdout and stderr (default:
    inherited); ``say``: told "starting <node>" for each."""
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
        if say is not None:
            say(f"starting {name}")
        process = subprocess.Popen(
            node_command(module, params, extra),
            start_new_session=True,
            env=node_environment(),
            stdout=output,
            stderr=subprocess.STDOUT if output is not None else None,
        )
        children.append(Child(name, process))
    return children


def exit_description(code: int | None) -> str:
    """``"exited (signal 9)"``, ``"exited (code 1)"``, or ``"is running"`` (``None``)."""
    if code is None:
        return "is running"
    return f"exited ({f'signal {-code}' if code < 0 else f'code {code}'})"


def exited(children: list[Child]) -> list[Child]:
    """The children whose process has ended."""
    return [c for c in children if c.process.poll() is not None]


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


def run_chain(
    params: list[Path],
    *,
    driver: bool = True,
    model: Path | None = None,
    grace: float = 5.0,
    say: Callable[[str], None] = print,
    warn: Callable[[str], None] = print,
) -> int:
    """Run the chain until SIGINT/SIGTERM (0) or until a node dies (1: the others are
    stopped, ``warn`` names the dead). Installs handlers for both signals."""
    stop: dict[str, int | None] = {"signal": None}

    def on_signal(signum: int, _frame: object) -> None:
        stop["signal"] = signum

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    children = start_chain(params, driver=driver, model=model, say=say)
    say("running; Ctrl-C stops every node")
    exit_code = 0
    while stop["signal"] is None:
        dead = exited(children)
        if dead:
            for c in dead:
                warn(f"{c.name} exited with {c.process.returncode}")
            exit_code = 1
            break
        time.sleep(POLL_S)
    stop_chain(children, grace)
    say("all nodes stopped")
    return exit_code


@contextmanager
def driver_with_client(
    client_name: str, threads: int = 2
) -> Iterator[tuple[subprocess.Popen[bytes], ChainClient]]:
    """For benchmarks and tests that talk to the driver alone: ``(driver, client)``, the
    ``fake_pioneer_driver`` as a child process (own session, the shipped configuration) and
    a :class:`~pioneer_push_predictor.ros.client.ChainClient` ``client_name`` of this
    process (publishing ``cmd_vel``, spun by ``threads`` threads). On the way out the
    client is closed and rclpy shut down, then the driver gets SIGINT (SIGKILL after 10 s)."""
    import rclpy

    from pioneer_push_predictor.config import config_files
    from pioneer_push_predictor.ros.client import ChainClient
    from pioneer_push_predictor.ros.dds import use_large_message_profile

    use_large_message_profile()
    driver = subprocess.Popen(
        node_command("pioneer_push_predictor.ros.fake_pioneer_driver", config_files(), []),
        start_new_session=True,
    )
    try:
        rclpy.init(args=["--ros-args"])
        client = ChainClient(name=client_name, cmd_vel=True, threads=threads)
        try:
            yield driver, client
        finally:
            client.close()
    finally:
        rclpy.utilities.try_shutdown()
        driver.send_signal(signal.SIGINT)
        try:
            driver.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            driver.kill()
