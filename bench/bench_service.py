"""Latency of ``/predict_push`` over DDS through a real predictor_node process.

Starts ``predictor_node`` as its own process (as ``pioneer-push bringup`` does) with the
shipped model (or ``--model``; without either, a small synthetic model, and the output
says so); the clients live in this process. Every request is a 4 s push, RO+3OE, cycling
over both links and the trained twists (front straight/left/right, side straight/left,
best of both straight). Three measurements, each the wall-clock round trip (call →
answer) and the predictor's own ``compute_time``:

- ``repeated``: ``--calls`` requests on one shot, each one a request asked before on it:
  first one untimed round of the cycled requests (``warm_up``, its round trips reported
  apart — its second call is the first for the other link on the shot and builds that
  link's query density, which the first request after the shot did not need), then the
  timed ones (the shot's caches are warm);
- ``first_after_new_shot``: for each of ``--shots`` new shots (MuJoCo depth shots of the
  cylinder, each from its own seed and pose), the time from publishing the shot's
  ``/surface_features`` to the answer about it (a request sent right after the shot; the
  answer's object stamp tells which shot it is about — an answer about the old shot is
  asked again, and the time still counts from the publication; ``requests_per_shot``
  says how many it took);
- ``concurrent_4``: 4 client nodes, each sending ``--calls`` / 2 requests back to back at
  the same time; errors are answers other than ``OK`` and calls without an answer.

Beside the times, each measurement reports the node process's CPU seconds per call (user +
system, from ``/proc``: what a loaded machine inflates least) and the load average before
and after it.

    PYTHONPATH=$PWD python bench/bench_service.py --out bench/results/service.json
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_report import machine, write_report

TIMEOUT_S = 60.0
ENV_CONTACTS = 3
DURATION_S = 4.0
#: (link, angular.z in deg/s) of the cycled requests.
REQUESTS = (("front", 0.0), ("side", 0.0), ("front", 10.0), ("side", 10.0), ("front", -10.0),
            ("", 0.0))  # fmt: skip
CLIENTS = 4


def _stats(values: list[float]) -> dict:
    a = np.asarray(values)
    return {
        "p50": float(np.percentile(a, 50)),
        "p95": float(np.percentile(a, 95)),
        "p99": float(np.percentile(a, 99)),
        "min": float(a.min()),
        "max": float(a.max()),
        "n": len(a),
    }


def _cpu_seconds(pid: int) -> float:
    """User + system CPU seconds of process ``pid`` so far (all its threads)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _model(path: Path | None, workdir: Path) -> tuple[Path, str]:
    from pioneer_push_predictor.config import shipped_model_path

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


def _cylinder_features(seed: int):
    from pioneer_push_predictor.features import extract_features
    from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
    from pioneer_push_predictor.sim import World, viewing_pose

    rng = np.random.default_rng(seed)
    world = World.from_object("cylinder")
    pose = make_pose([1.2, rng.uniform(-0.1, 0.1), world.spec.rest_height],
                     quat_from_yaw(rng.uniform(-np.pi, np.pi)))  # fmt: skip
    world.place(viewing_pose(pose, heading=0.0), pose, 0.25)
    return extract_features(world.depth_cloud(seed), world.camera_pose(), rng=seed)


def _request(i: int):
    from pioneer_push_predictor.ros.client import predict_request

    link, wz_deg = REQUESTS[i % len(REQUESTS)]
    return predict_request(
        (0.1, math.radians(wz_deg)), DURATION_S, link=link, num_env_contacts=ENV_CONTACTS
    )


def _call(client, request):
    """(seconds, response or None)."""
    from pioneer_push_predictor.ros.client import call
    from pioneer_push_predictor.ros.errors import NoAnswerError

    t0 = time.perf_counter()
    try:
        response = call(client, request, TIMEOUT_S)
    except NoAnswerError:
        return time.perf_counter() - t0, None
    return time.perf_counter() - t0, response


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, help="model file (default: the shipped model)")
    parser.add_argument("--calls", type=int, default=60, help="repeated requests on one shot")
    parser.add_argument("--shots", type=int, default=12, help="new shots for the first request")
    parser.add_argument("--budget", default="default", choices=["default", "paper"])
    parser.add_argument("--out", type=Path, default=Path("bench/results/service.json"))
    args = parser.parse_args()
    command = "PYTHONPATH=$PWD python " + " ".join(sys.argv)

    import rclpy
    from pioneer_push_predictor_interfaces.srv import PredictPush
    from sensor_msgs.msg import PointCloud2

    from pioneer_push_predictor.config import config_files
    from pioneer_push_predictor.ros import conversions as conv
    from pioneer_push_predictor.ros.pointcloud2 import features_to_cloud
    from pioneer_push_predictor.ros.predictor_node import LATCHED_QOS
    from pioneer_push_predictor.ros.processes import node_command
    from pioneer_push_predictor.ros.spin import Spinner

    workdir = Path(tempfile.mkdtemp(prefix="bench_service_"))
    model, kind = _model(args.model, workdir)
    shots = [_cylinder_features(seed) for seed in range(1, args.shots + 2)]
    params = ["-p", f"predictor_node:model_path:={model}", "-p",
              f"predictor_node:budget:={args.budget}", "-p",
              "predictor_node:stale_after:=0.0"]  # fmt: skip
    node_process = subprocess.Popen(
        node_command("pioneer_push_predictor.ros.predictor_node", config_files(), params),
        start_new_session=True,
    )
    rclpy.init(args=["--ros-args"])
    nodes = [rclpy.create_node(f"bench_service_{i}") for i in range(CLIENTS)]
    spinner = Spinner(nodes=nodes, threads=CLIENTS + 1)
    results = {}
    try:
        node = nodes[0]
        publisher = node.create_publisher(PointCloud2, "surface_features", LATCHED_QOS)
        clients = [n.create_client(PredictPush, "predict_push") for n in nodes]
        for client in clients:
            if not client.wait_for_service(timeout_sec=TIMEOUT_S):
                sys.exit("bench_service: predictor_node did not come up")

        def publish(features) -> float:
            """Publish a shot; its stamp (s)."""
            stamp = node.get_clock().now().to_msg()
            publisher.publish(features_to_cloud(features, "odom", stamp))
            return conv.time_from_msg(stamp)

        def about(response, stamp: float) -> bool:
            return abs(conv.time_from_msg(response.object_pose.header.stamp) - stamp) < 1e-6

        def phase_start() -> tuple[float, float]:
            return _cpu_seconds(node_process.pid), os.getloadavg()[0]

        def phase_end(start: tuple[float, float], calls: int) -> dict:
            return {
                "node_cpu_s_per_call": (_cpu_seconds(node_process.pid) - start[0]) / calls,
                "load_average_1min": [start[1], os.getloadavg()[0]],
            }

        # First request after each new shot (the first shot also warms the node up).
        first, first_compute, asks = [], [], []
        start = phase_start()
        for k, features in enumerate(shots):
            if k == 1:
                start = phase_start()
            t0 = time.perf_counter()
            stamp = publish(features)
            n_asks = 0
            while True:
                n_asks += 1
                _seconds, response = _call(clients[0], _request(k))
                if response is None:
                    sys.exit("bench_service: no answer")
                if response.status == PredictPush.Response.OK and about(response, stamp):
                    break
                if response.status not in (PredictPush.Response.OK,
                                           PredictPush.Response.NO_OBJECT):  # fmt: skip
                    sys.exit(f"bench_service: refused: {response.message}")
                if time.perf_counter() - t0 > TIMEOUT_S:
                    sys.exit("bench_service: the node never saw the new shot")
            if k > 0:
                first.append(time.perf_counter() - t0)
                first_compute.append(response.compute_time)
                asks.append(n_asks)
        results["first_after_new_shot"] = {
            "round_trip_s": _stats(first), "compute_time_s": _stats(first_compute), "errors": 0,
            "requests_per_shot": asks, **phase_end(start, len(first)),
        }  # fmt: skip

        # Repeated requests on the last shot: one round of the cycled requests first (the
        # other link's query density is built in it), reported apart.
        warm_up = []
        for i in range(len(REQUESTS)):
            seconds, response = _call(clients[0], _request(i))
            if response is None or response.status != PredictPush.Response.OK:
                sys.exit(f"bench_service: refused: {response and response.message}")
            warm_up.append({"call": i, "request": list(REQUESTS[i]), "round_trip_s": seconds,
                            "compute_time_s": response.compute_time})  # fmt: skip
        repeated, repeated_compute = [], []
        start = phase_start()
        for i in range(args.calls):
            seconds, response = _call(clients[0], _request(i))
            if response is None or response.status != PredictPush.Response.OK:
                sys.exit(f"bench_service: refused: {response and response.message}")
            repeated.append(seconds)
            repeated_compute.append(response.compute_time)
        slowest = sorted(range(len(repeated)), key=lambda i: -repeated[i])[:5]
        results["repeated"] = {
            "round_trip_s": _stats(repeated), "compute_time_s": _stats(repeated_compute),
            "errors": 0, **phase_end(start, args.calls), "warm_up": warm_up,
            "slowest": [{"call": i, "request": list(REQUESTS[i % len(REQUESTS)]),
                         "round_trip_s": repeated[i], "compute_time_s": repeated_compute[i]}
                        for i in slowest],
        }  # fmt: skip

        # 4 clients at once.
        per_client = max(1, args.calls // 2)
        lock = threading.Lock()
        together, together_compute, errors = [], [], []

        def worker(c: int) -> None:
            for i in range(per_client):
                seconds, response = _call(clients[c], _request(i + c))
                with lock:
                    if response is None or response.status != PredictPush.Response.OK:
                        errors.append(None if response is None else response.message)
                    else:
                        together.append(seconds)
                        together_compute.append(response.compute_time)

        threads = [threading.Thread(target=worker, args=(c,)) for c in range(CLIENTS)]
        start = phase_start()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        results["concurrent_4"] = {
            "round_trip_s": _stats(together), "compute_time_s": _stats(together_compute),
            "errors": len(errors), "calls": CLIENTS * per_client,
            **phase_end(start, CLIENTS * per_client),
        }  # fmt: skip
        for name, r in results.items():
            rt = r["round_trip_s"]
            print(
                f"{name:>22}: round trip p50 {rt['p50'] * 1000:6.1f} ms, p99 "
                f"{rt['p99'] * 1000:6.1f} ms (n {rt['n']}, errors {r['errors']}); in the "
                f"predictor p50 {r['compute_time_s']['p50'] * 1000:6.1f} ms; node CPU "
                f"{r['node_cpu_s_per_call'] * 1000:6.1f} ms per call; load "
                f"{r['load_average_1min'][0]:.1f} -> {r['load_average_1min'][1]:.1f}",
                flush=True,
            )
        trips = ", ".join(f"{w['round_trip_s'] * 1000:.0f}" for w in warm_up)
        print(f"{'repeated warm-up':>22}: round trips {trips} ms", flush=True)
    finally:
        spinner.stop()
        for node in nodes:
            node.destroy_node()
        rclpy.utilities.try_shutdown()
        node_process.send_signal(2)
        try:
            node_process.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            node_process.kill()
    report = {
        "what": (
            "seconds per /predict_push call (4 s pushes, RO+3OE, both links) from clients in "
            "another process than predictor_node, cylinder shots"
        ),
        "command": command,
        "model": str(model),
        "model_kind": kind,
        "budget": args.budget,
        "features": len(shots[0]),
        "machine": machine(load_average_1min=os.getloadavg()[0]),
        "results": results,
    }
    write_report(args.out, report, "bench_service")


if __name__ == "__main__":
    main()
