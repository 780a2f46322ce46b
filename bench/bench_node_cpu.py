"""CPU of the chain's heavy steps: predictor_node with a shot per second, feature extraction.

1. ``predictor_node`` as its own process (as ``pioneer-push bringup`` starts it, one compute
   thread), the shipped model, a new ``/surface_features`` shot of the cylinder every
   second (five MuJoCo shots in turn) for ``--seconds``: its CPU seconds (``/proc``) when
   nobody calls and nobody subscribes to ``/query_poses`` (``idle``), the same with a
   ``/query_poses`` subscriber (``idle_query_subscriber``: what every shot cost before the
   node computed query poses only for subscribers), and with one client calling
   ``/predict_push`` back to back (``calls``, ``calls_query_subscriber``: the mix of the
   soak's requests — best link, front, side; RO and RO+3OE; 4 s straight pushes; 5
   predictions): CPU per call and the round trip.
2. Feature extraction of one 640×480 depth shot (``features.extract_features``) in a fresh
   interpreter with the default thread pools and with ``OMP_NUM_THREADS`` /
   ``OPENBLAS_NUM_THREADS`` = 1: CPU and wall seconds per shot.

    PYTHONPATH=$PWD python bench/bench_node_cpu.py --out bench/results/node_cpu.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np

_EXTRACT = """
import json, time
from pioneer_push_predictor.features import extract_features
from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
from pioneer_push_predictor.sim import World, viewing_pose
world = World.from_object("cylinder")
pose = make_pose([1.2, 0.0, world.spec.rest_height], quat_from_yaw(0.3))
world.place(viewing_pose(pose, heading=0.0), pose, 0.25)
clouds = [world.depth_cloud(s) for s in range(6)]
cam = world.camera_pose()
extract_features(clouds[0], cam, rng=0)
w, t = time.perf_counter(), time.process_time()
for i in range(1, 6):
    extract_features(clouds[i], cam, rng=i)
cpu, wall = (time.process_time() - t) / 5, (time.perf_counter() - w) / 5
print(json.dumps({"cpu_s": cpu, "wall_s": wall}))
"""
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _extraction(single: bool) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in THREAD_VARS}
    if single:
        env.update({k: "1" for k in THREAD_VARS})
    done = subprocess.run([sys.executable, "-c", _EXTRACT], env=env, capture_output=True,
                          text=True, check=True)  # fmt: skip
    return json.loads(done.stdout.strip().splitlines()[-1])


def _shot(seed: int):
    from pioneer_push_predictor.features import extract_features
    from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
    from pioneer_push_predictor.sim import World, viewing_pose

    world = World.from_object("cylinder")
    pose = make_pose([1.2, 0.0, world.spec.rest_height], quat_from_yaw(0.4 * seed))
    world.place(viewing_pose(pose, heading=0.0), pose, 0.25)
    return extract_features(world.depth_cloud(seed), world.camera_pose(), rng=seed)


def _predictor_cpu(seconds: float) -> dict:
    import rclpy
    from geometry_msgs.msg import PoseArray
    from pioneer_push_predictor_interfaces.srv import PredictPush
    from sensor_msgs.msg import PointCloud2

    from pioneer_push_predictor.config import config_files
    from pioneer_push_predictor.ros.client import call, predict_request
    from pioneer_push_predictor.ros.pointcloud2 import features_to_cloud
    from pioneer_push_predictor.ros.predictor_node import LATCHED_QOS
    from pioneer_push_predictor.ros.processes import node_command, node_environment
    from pioneer_push_predictor.ros.spin import Spinner
    from pioneer_push_predictor.soak import cpu_seconds

    shots = [_shot(s) for s in range(1, 6)]
    process = subprocess.Popen(
        node_command("pioneer_push_predictor.ros.predictor_node", config_files(),
                     ["-p", "predictor_node:stale_after:=0.0"]),
        start_new_session=True, env=node_environment(),
    )  # fmt: skip
    rclpy.init(args=["--ros-args"])
    node = rclpy.create_node("bench_node_cpu")
    spinner = Spinner(nodes=[node], threads=3)
    stop = threading.Event()
    out: dict = {}
    try:
        publisher = node.create_publisher(PointCloud2, "surface_features", LATCHED_QOS)
        client = node.create_client(PredictPush, "predict_push")
        if not client.wait_for_service(timeout_sec=90.0):
            sys.exit("bench_node_cpu: predictor_node did not come up")

        def shoot() -> None:
            i = 0
            while not stop.is_set():
                stamp = node.get_clock().now().to_msg()
                publisher.publish(features_to_cloud(shots[i % len(shots)], "odom", stamp))
                i += 1
                stop.wait(1.0)

        threading.Thread(target=shoot, daemon=True).start()
        time.sleep(5.0)
        requests = [predict_request((0.1, 0.0), 4.0, link=link, num_env_contacts=k,
                                    num_predictions=5)
                    for k in (0, 3) for link in ("", "front", "side")]  # fmt: skip

        def measure(name: str, calls: bool) -> None:
            c0, t0 = cpu_seconds(process.pid), time.monotonic()
            latencies: list[float] = []
            while time.monotonic() - t0 < seconds:
                if not calls:
                    time.sleep(0.5)
                    continue
                s = time.perf_counter()
                call(client, requests[len(latencies) % len(requests)], 60.0)
                latencies.append(time.perf_counter() - s)
            wall, cpu = time.monotonic() - t0, cpu_seconds(process.pid) - c0
            row = {"wall_s": wall, "cpu_s": cpu, "cores": cpu / wall}
            if calls:
                row.update(calls=len(latencies), cpu_per_call_s=cpu / len(latencies),
                           round_trip_p50_s=float(np.median(latencies)))  # fmt: skip
            out[name] = row
            print(f"bench_node_cpu: {name}: {row}", flush=True)

        measure("idle", calls=False)
        subscription = node.create_subscription(PoseArray, "query_poses", lambda _m: None,
                                                LATCHED_QOS)  # fmt: skip
        time.sleep(2.0)
        measure("idle_query_subscriber", calls=False)
        measure("calls_query_subscriber", calls=True)
        node.destroy_subscription(subscription)
        time.sleep(2.0)
        measure("calls", calls=True)
    finally:
        stop.set()
        spinner.stop()
        process.terminate()
        process.wait(timeout=20.0)
        rclpy.try_shutdown()
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=40.0, help="seconds per measurement")
    parser.add_argument("--out", type=Path, default=Path("bench/results/node_cpu.json"))
    args = parser.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    result = {
        "what": "CPU of predictor_node with a shot per second, and of one shot's feature "
        "extraction by thread-pool setting",
        "command": "PYTHONPATH=$PWD python bench/bench_node_cpu.py " + " ".join(sys.argv[1:]),
        "predictor_node": _predictor_cpu(args.seconds),
        "extract_features": {
            "default_threads": _extraction(False),
            "one_thread": _extraction(True),
        },
        "machine": {"cores_visible": os.cpu_count(), "load_average_end": list(os.getloadavg())},
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result["extract_features"]))
    print(f"bench_node_cpu: wrote {args.out}")


if __name__ == "__main__":
    main()
