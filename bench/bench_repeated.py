"""Where a repeated ``/predict_push`` request's time goes, in-process (no DDS).

A ``PredictorNode`` in this process (the shipped model, RO+3OE, 4 s pushes cycling over
both links and the trained twists, as ``bench_service.py``) on one MuJoCo cylinder shot;
``--calls`` requests through the node's own request handler (after 6 that warm the shot's
caches). Per call, wall-clock and this process's CPU time of:

- ``handler``: the node's handling of one request (checks, ``PushService.predict``, the
  response message);
- ``service``: ``PushService.predict`` alone, and ``prediction``: the predictor's own
  ``compute_time`` inside it;
- ``serialize`` / ``deserialize``: the response to and from its wire format (what
  rclpy does on each side of DDS);
- ``markers``: drawing the answer's ``predicted_poses`` markers (the node does it after
  the answer, only while someone subscribes).

With ``--profile N`` it also prints cProfile's N functions of the largest own time over
the same calls (slower: the profiler's overhead falls on every Python call).

    PYTHONPATH=$PWD python bench/bench_repeated.py --out bench/results/repeated.json
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import sys
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_report import machine, ms_stats, write_report
from bench_service import _cylinder_features, _request

SHOT_SEED = 13
WARM_UP = 6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=60)
    parser.add_argument(
        "--profile",
        type=int,
        default=0,
        metavar="N",
        help="also print cProfile's N functions of the largest own time",
    )
    parser.add_argument("--out", type=Path, default=Path("bench/results/repeated.json"))
    args = parser.parse_args()
    command = "PYTHONPATH=$PWD python " + " ".join(sys.argv)

    import rclpy
    from pioneer_push_predictor_interfaces.srv import PredictPush
    from rclpy.serialization import deserialize_message, serialize_message

    from pioneer_push_predictor.ros.markers import prediction_markers
    from pioneer_push_predictor.ros.pointcloud2 import features_to_cloud
    from pioneer_push_predictor.ros.predictor_node import PredictorNode

    rclpy.init(args=["--ros-args", "-p", "predictor_node:stale_after:=0.0"])
    node = PredictorNode()
    load = [os.getloadavg()[0]]
    try:
        shot = _cylinder_features(SHOT_SEED)
        node._on_features(features_to_cloud(shot, "odom", node.get_clock().now().to_msg()))
        core_predict = node._core.predict
        service_wall: list[float] = []
        service_cpu: list[float] = []

        def timed_predict(*a, **kw):
            t, c = time.perf_counter(), time.process_time()
            answer = core_predict(*a, **kw)
            service_wall.append(time.perf_counter() - t)
            service_cpu.append(time.process_time() - c)
            return answer

        # An instance attribute that shadows PushService.predict (timed).
        node._core.predict = timed_predict  # type: ignore[method-assign]
        wall: dict[str, list[float]] = {
            k: [] for k in ("handler", "serialize", "deserialize", "markers")
        }
        cpu: dict[str, list[float]] = {k: [] for k in wall}
        prediction: list[float] = []

        def timed(name, fn, *a):
            t, c = time.perf_counter(), time.process_time()
            out = fn(*a)
            wall[name].append(time.perf_counter() - t)
            cpu[name].append(time.process_time() - c)
            return out

        for i in range(WARM_UP + args.calls):
            response = timed("handler", node._answer, _request(i), PredictPush.Response())
            data = timed("serialize", serialize_message, response)
            timed("deserialize", deserialize_message, data, PredictPush.Response)
            job = node._markers_job
            if job is None:
                raise RuntimeError("the node's handler left no markers job after an answer")
            prediction_, features, header = job
            timed("markers", prediction_markers, prediction_, features, header.frame_id,
                  header.stamp)  # fmt: skip
            prediction.append(response.compute_time)
        keep = slice(WARM_UP, None)
        results: dict[str, Any] = {
            "wall_ms": {k: ms_stats(v[keep]) for k, v in wall.items()},
            "cpu_ms": {k: ms_stats(v[keep]) for k, v in cpu.items()},
        }
        results["wall_ms"]["service"] = ms_stats(service_wall[keep])
        results["cpu_ms"]["service"] = ms_stats(service_cpu[keep])
        results["wall_ms"]["prediction"] = ms_stats(prediction[keep])
        results["response_bytes"] = len(data)
        if args.profile:
            profiler = cProfile.Profile()
            profiler.enable()
            for i in range(args.calls):
                node._answer(_request(i), PredictPush.Response())
            profiler.disable()
            stats = pstats.Stats(profiler)
            stats.sort_stats("tottime").print_stats(args.profile)
        load.append(os.getloadavg()[0])
    finally:
        node.destroy_node()
        rclpy.utilities.try_shutdown()
    for name in ("handler", "service", "prediction", "serialize", "deserialize", "markers"):
        w = results["wall_ms"][name]
        c = results["cpu_ms"].get(name)
        cpu_text = f", CPU p50 {c['p50']:6.2f} ms" if c else ""
        print(f"{name:>12}: wall p50 {w['p50']:6.2f} ms (min {w['min']:6.2f}){cpu_text}")
    report = {
        "what": (
            "one repeated /predict_push request in-process (no DDS): the node's handler, "
            "PushService.predict, the prediction's compute_time, the response's (de)serialisation"
            " and its markers; RO+3OE, 4 s pushes, both links, one cylinder shot"
        ),
        "command": command,
        "machine": machine(load_average_1min=load),
        "results": results,
    }
    write_report(args.out, report, "bench_repeated")


if __name__ == "__main__":
    main()
