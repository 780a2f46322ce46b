"""``/predict_push`` while the chain delivers a new object every second (camera at 1 Hz).

Starts ``fake_pioneer_driver`` and ``pointcloud_node`` as their own processes (shipped
configuration: a camera shot per second, so every answer is about a new object) and a
``predictor_node`` (shipped model) in this process, then calls ``/predict_push`` ``--calls``
times, 0.5 s apart, waiting up to ``--timeout`` s for each answer. Reports how many were
answered, by status, and the round-trip latency; writes JSON.

    PYTHONPATH=$PWD python bench/bench_predict_live.py --out bench/results/predict_live.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=40)
    parser.add_argument("--timeout", type=float, default=60.0)
    parser.add_argument("--out", type=Path, default=Path("bench/results/predict_live.json"))
    args = parser.parse_args()

    import rclpy
    from pioneer_push_predictor_interfaces.srv import PredictPush
    from rclpy.parameter import Parameter

    from pioneer_push_predictor.config import config_files, shipped_model_path
    from pioneer_push_predictor.ros.client import call
    from pioneer_push_predictor.ros.dds import use_large_message_profile
    from pioneer_push_predictor.ros.errors import NoAnswerError
    from pioneer_push_predictor.ros.predictor_node import PredictorNode
    from pioneer_push_predictor.ros.processes import node_command
    from pioneer_push_predictor.ros.spin import Spinner

    use_large_message_profile()
    processes = [
        subprocess.Popen(
            node_command(f"pioneer_push_predictor.ros.{m}", config_files(), []),
            start_new_session=True,
        )
        for m in ("fake_pioneer_driver", "pointcloud_node")
    ]
    rclpy.init(args=["--ros-args"])
    predictor = PredictorNode(
        parameter_overrides=[Parameter("model_path", value=str(shipped_model_path()))]
    )
    node = rclpy.create_node("bench_predict_live")
    spinner = Spinner(nodes=[predictor, node], threads=5)
    statuses: dict[str, int] = {}
    latencies: list[float] = []
    lost = 0
    try:
        client = node.create_client(PredictPush, "predict_push")
        client.wait_for_service(timeout_sec=60.0)
        request = PredictPush.Request(duration=4.0, num_env_contacts=0, num_predictions=1)
        request.action.linear.x = 0.1
        deadline = time.monotonic() + 120.0
        while predictor.features_received == 0 and time.monotonic() < deadline:
            time.sleep(0.2)  # the first object
        for k in range(args.calls):
            t0 = time.perf_counter()
            try:
                response = call(client, request, args.timeout)
            except NoAnswerError:
                lost += 1
                print(f"call {k}: no answer within {args.timeout:g} s", flush=True)
                continue
            latencies.append(time.perf_counter() - t0)
            name = {0: "OK", 1: "NO_OBJECT", 2: "STALE_OBJECT"}.get(
                response.status, str(response.status)
            )
            statuses[name] = statuses.get(name, 0) + 1
            time.sleep(0.5)
    finally:
        spinner.stop()
        predictor.destroy_node()
        node.destroy_node()
        rclpy.utilities.try_shutdown()
        for p in processes:
            p.send_signal(2)
        for p in processes:
            try:
                p.wait(timeout=10.0)
            except subprocess.TimeoutExpired:
                p.kill()
    a = np.asarray(latencies)
    report = {
        "what": "/predict_push round trips while a new object arrives every second",
        "command": "PYTHONPATH=$PWD python bench/bench_predict_live.py " + " ".join(sys.argv[1:]),
        "load_average_at_end": [round(v, 2) for v in os.getloadavg()],
        "calls": args.calls,
        "no_answer": lost,
        "statuses": statuses,
        "objects_received": predictor.features_received,
        "latency_s": (
            {
                "p50": float(np.percentile(a, 50)),
                "p99": float(np.percentile(a, 99)),
                "max": float(a.max()),
            }
            if len(a)
            else {}
        ),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
