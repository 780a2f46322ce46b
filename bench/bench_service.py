"""Round-trip latency of ``/predict_push`` (RO and RO+3OE) through a real predictor_node.

Starts ``predictor_node`` as its own process (as ``pioneer-push bringup`` does) with the
shipped model (or ``--model``; without either, a small synthetic model, and the output
says so), publishes one MuJoCo shot of the cylinder on ``/surface_features``, and calls
the service ``--calls`` times per predictor from a client in this process. Reports p50 and
p95 of the round trip (call → answer, wall clock) and of the predictor's own
``compute_time``, and writes JSON.

    PYTHONPATH=$PWD python bench/bench_service.py --out bench/results/service.json
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

PREDICTORS = {"ro": 0, "ro3oe": 3}
TIMEOUT_S = 60.0


def _stats(values: list[float]) -> dict:
    a = np.asarray(values)
    return {"p50": float(np.percentile(a, 50)), "p95": float(np.percentile(a, 95)),
            "min": float(a.min()), "n": len(a)}  # fmt: skip


def _model(path: Path | None, workdir: Path) -> tuple[Path, str]:
    from pioneer_push_predictor.push_service import shipped_model_path

    if path is not None:
        return path, "given"
    shipped = shipped_model_path()
    if shipped.is_file():
        return shipped, "shipped"
    from pioneer_push_predictor.learning import save_model
    from pioneer_push_predictor.learning.synthetic import synthetic_training_set

    print(f"bench_service: no shipped model at {shipped}; using a synthetic one", flush=True)
    out = workdir / "synthetic.npz"
    save_model(synthetic_training_set(contacts_per_link=15, repeats=2, seed=0)[0], out)
    return out, "synthetic (no shipped model)"


def _cylinder_features():
    from pioneer_push_predictor.features import extract_features
    from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
    from pioneer_push_predictor.sim import World, viewing_pose

    world = World.from_object("cylinder")
    pose = make_pose([1.2, 0.1, world.spec.rest_height], quat_from_yaw(0.0))
    world.place(viewing_pose(pose, heading=0.0), pose, 0.25)
    return extract_features(world.depth_cloud(1), world.camera_pose(), rng=1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, help="model file (default: the shipped model)")
    parser.add_argument("--calls", type=int, default=30, help="calls per predictor")
    parser.add_argument("--budget", default="default", choices=["default", "paper"])
    parser.add_argument("--out", type=Path, default=Path("bench/results/service.json"))
    args = parser.parse_args()

    import rclpy
    from pioneer_push_predictor_interfaces.srv import PredictPush
    from rclpy.executors import MultiThreadedExecutor
    from sensor_msgs.msg import PointCloud2

    from pioneer_push_predictor.commands.bringup import node_command
    from pioneer_push_predictor.config import config_files
    from pioneer_push_predictor.ros.pointcloud2 import features_to_cloud
    from pioneer_push_predictor.ros.predictor_node import LATCHED_QOS

    workdir = Path(tempfile.mkdtemp(prefix="bench_service_"))
    model, kind = _model(args.model, workdir)
    features = _cylinder_features()
    params = ["-p", f"predictor_node:model_path:={model}", "-p",
              f"predictor_node:budget:={args.budget}"]  # fmt: skip
    node_process = subprocess.Popen(
        node_command("pioneer_push_predictor.ros.predictor_node", config_files(), params),
        start_new_session=True,
    )
    rclpy.init(args=["--ros-args"])
    node = rclpy.create_node("bench_service")
    executor = MultiThreadedExecutor(num_threads=2)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    results = {}
    try:
        publisher = node.create_publisher(PointCloud2, "surface_features", LATCHED_QOS)
        client = node.create_client(PredictPush, "predict_push")
        if not client.wait_for_service(timeout_sec=TIMEOUT_S):
            sys.exit("bench_service: predictor_node did not come up")
        publisher.publish(features_to_cloud(features, "odom", node.get_clock().now().to_msg()))

        def call(env: int):
            request = PredictPush.Request(duration=4.0, num_env_contacts=env)
            request.action.linear.x = 0.1
            done = threading.Event()
            t0 = time.perf_counter()
            future = client.call_async(request)
            future.add_done_callback(lambda _f: done.set())
            if not done.wait(TIMEOUT_S):
                sys.exit("bench_service: no answer")
            return time.perf_counter() - t0, future.result()

        deadline = time.monotonic() + TIMEOUT_S
        while not call(0)[1].success:  # until the features arrived (and warm-up)
            if time.monotonic() > deadline:
                sys.exit(f"bench_service: the predictor refuses: {call(0)[1].message}")
            time.sleep(0.1)
        for name, env in PREDICTORS.items():
            round_trip, compute = [], []
            for _ in range(args.calls):
                seconds, response = call(env)
                if not response.success:
                    sys.exit(f"bench_service: refused: {response.message}")
                round_trip.append(seconds)
                compute.append(response.compute_time)
            results[name] = {"round_trip_s": _stats(round_trip), "compute_time_s": _stats(compute)}
            print(
                f"{name:>6}: round trip p50 {results[name]['round_trip_s']['p50'] * 1000:6.1f} ms,"
                f" p95 {results[name]['round_trip_s']['p95'] * 1000:6.1f} ms; in the predictor "
                f"p50 {results[name]['compute_time_s']['p50'] * 1000:6.1f} ms",
                flush=True,
            )
    finally:
        executor.shutdown(timeout_sec=5.0)
        node.destroy_node()
        rclpy.utilities.try_shutdown()
        node_process.send_signal(2)
        try:
            node_process.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            node_process.kill()
    report = {
        "what": "seconds per /predict_push call through a predictor_node process, cylinder shot",
        "model": str(model),
        "model_kind": kind,
        "budget": args.budget,
        "features": len(features),
        "machine": {"python": platform.python_version(), "cores_visible": os.cpu_count()},
        "results": results,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=2) + "\n")
    print(f"bench_service: wrote {args.out}")


if __name__ == "__main__":
    main()
