"""How often stopping an executor leaves a callback to meet a destroyed entity.

Each run spins two nodes with 1 kHz timers (one callback sleeps 2 ms) for 0.1 s, stops the
executor, destroys the nodes and shuts rclpy down; rclpy prints "The following exception
was never retrieved: cannot use Destroyable because destruction was requested" for each
callback that met a destroyed entity. ``multi``: rclpy's ``MultiThreadedExecutor`` stopped
with ``shutdown()`` (what ``replay --with-driver`` did); ``spinner``: the single-threaded
spinner, one per node, it uses now (``ros/spin.py``)::

    python scripts/check_executor_stop.py multi --runs 100
    python scripts/check_executor_stop.py spinner --runs 100
"""

from __future__ import annotations

import argparse
import gc
import io
import os
import sys
import threading
import time


def _run_once(mode: str, i: int) -> None:
    import rclpy
    from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor

    from pioneer_push_predictor.ros.spin import Spinner

    context = rclpy.Context()
    rclpy.init(context=context)
    nodes = [rclpy.create_node(f"n{i}_{k}", context=context) for k in range(2)]
    nodes[0].create_timer(0.001, lambda: time.sleep(0.002))
    nodes[1].create_timer(0.001, lambda: None)
    if mode == "multi":
        executor = MultiThreadedExecutor(num_threads=4, context=context)
        for node in nodes:
            executor.add_node(node)

        def spin() -> None:
            try:
                executor.spin()
            except ExternalShutdownException:
                pass

        thread = threading.Thread(target=spin, daemon=True)
        thread.start()
        time.sleep(0.1)
        executor.shutdown(timeout_sec=5.0)
        thread.join(timeout=5.0)
    else:
        spinners = [Spinner(context, [node]) for node in nodes]
        time.sleep(0.1)
        for spinner in spinners:
            spinner.stop()
    for node in nodes:
        node.destroy_node()
    rclpy.try_shutdown(context=context)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("mode", choices=("multi", "spinner"))
    parser.add_argument("--runs", type=int, default=100)
    args = parser.parse_args(argv)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    stray = 0
    real_stderr = sys.stderr
    for i in range(args.runs):
        sys.stderr = captured = io.StringIO()  # rclpy prints the stray line from __del__
        try:
            _run_once(args.mode, i)
            gc.collect()
        finally:
            sys.stderr = real_stderr
        stray += "never retrieved" in captured.getvalue()
    print(f"{args.mode}: {stray} of {args.runs} runs printed the stray exception")
    return 0


if __name__ == "__main__":
    sys.exit(main())
