"""What a new shot costs ``PushService`` in-process, without DDS: where the first request's
time goes.

The shipped model, RO+3OE, 4 s pushes cycling over both links and the trained twists
(as ``bench_service.py``), on ``--shots`` MuJoCo cylinder shots. Per shot: the first
request (one link's query density, then the prediction), split into the query density
(``build``: generating and collision-testing link poses; ``rank``: each kernel's own
``Q^L``), the start pose and the rest; then ``--calls`` repeated requests on the last shot.
The requests run in a worker thread with ``predictor_node``'s memory settings
(:func:`~pioneer_push_predictor.ros.memory.keep_temporaries_on_heap`; ``--memory`` to
compare), as in the node, and the minor page faults of the process are counted.

    PYTHONPATH=$PWD python bench/bench_first_request.py --out bench/results/first_request.json
"""

from __future__ import annotations

import argparse
import functools
import math
import os
import resource
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_report import machine, ms_stats, write_report
from bench_service import DURATION_S, ENV_CONTACTS, REQUESTS, _cylinder_features


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shots", type=int, default=12)
    parser.add_argument("--calls", type=int, default=60)
    parser.add_argument("--memory", default="predictor", choices=["predictor", "flat", "default"],
                        help="glibc malloc settings: predictor_node's (default), the other "
                        "nodes' (flat) or glibc's own (default)")  # fmt: skip
    parser.add_argument("--out", type=Path, default=Path("bench/results/first_request.json"))
    args = parser.parse_args()
    command = "PYTHONPATH=$PWD python " + " ".join(sys.argv)

    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.learning import query as query_module
    from pioneer_push_predictor.push_request import RequestLimits, validate_request
    from pioneer_push_predictor.push_service import (
        PushService,
        ServiceSettings,
        features_from_arrays,
    )
    from pioneer_push_predictor.ros.memory import (
        keep_resident_size_flat,
        keep_temporaries_on_heap,
    )
    from pioneer_push_predictor.ros.predictor_node import load_predictor
    from pioneer_push_predictor.soak import rss_bytes

    memory = args.memory
    if memory != "default":
        keep_resident_size_flat()  # what every node does first
    if memory == "predictor":
        keep_temporaries_on_heap()
    service = PushService(load_predictor(shipped_model_path(), "default"),
                          ServiceSettings(stale_after=0.0))  # fmt: skip
    shots = []
    for seed in range(1, args.shots + 2):
        f = _cylinder_features(seed)
        shots.append(features_from_arrays(f.poses, f.curvatures, 0.0))  # as the node does

    def request(i: int):
        link, wz = REQUESTS[i % len(REQUESTS)]
        return validate_request(
            link=link, linear=[0.1, 0.0, 0.0], angular=[0.0, 0.0, math.radians(wz)],
            duration=DURATION_S, num_env_contacts=ENV_CONTACTS, num_predictions=0,
            use_link_pose=False, link_pose=None, use_object_pose=False, object_pose=None,
            predictor="", limits=RequestLimits(),
        )  # fmt: skip

    # Time the two parts of a query density where they are called.
    parts = {"build": 0.0, "rank": 0.0}
    build, rank = query_module.build_query_density, query_module.QueryDensity.kernel_log_q

    def timed_build(*a, **k):
        t = time.perf_counter()
        try:
            return build(*a, **k)
        finally:
            parts["build"] += time.perf_counter() - t

    def timed_rank(self):
        t = time.perf_counter()
        try:
            return rank.func(self)
        finally:
            parts["rank"] += time.perf_counter() - t

    from pioneer_push_predictor.learning import predictor as predictor_module

    # The predictor module imports build_query_density without re-exporting it.
    predictor_module.build_query_density = timed_build  # type: ignore[attr-defined]
    ranked = functools.cached_property(timed_rank)
    ranked.__set_name__(query_module.QueryDensity, "kernel_log_q")
    query_module.QueryDensity.kernel_log_q = ranked  # type: ignore[assignment]

    report: dict = {}

    def run() -> None:
        rows: dict[str, list[float]] = {"first_s": [], "build_s": [], "rank_s": [], "cpu_s": []}
        faults0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        for k, features in enumerate(shots):
            service.set_features(features, 0.0)
            parts["build"] = parts["rank"] = 0.0
            c0, t0 = time.thread_time(), time.perf_counter()
            service.predict(request(k), 0.0)
            if k == 0:
                continue  # warms the model's first-use statistics up
            rows["first_s"].append(time.perf_counter() - t0)
            rows["cpu_s"].append(time.thread_time() - c0)
            rows["build_s"].append(parts["build"])
            rows["rank_s"].append(parts["rank"])
        faults1 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        repeated = []
        for i in range(args.calls):
            t0 = time.perf_counter()
            service.predict(request(i), 0.0)
            repeated.append(time.perf_counter() - t0)
        report["first_after_new_shot_ms"] = {name: ms_stats(v) for name, v in rows.items()}
        report["minor_page_faults_per_new_shot"] = (faults1 - faults0) / (len(shots) - 1)
        report["repeated_ms"] = ms_stats(repeated)
        report["resident_mb"] = rss_bytes(os.getpid()) / 2**20

    load = os.getloadavg()[0]
    worker = threading.Thread(target=run, name="worker")
    worker.start()
    worker.join()
    first = report["first_after_new_shot_ms"]
    print(
        f"first request after a new shot: p50 {first['first_s']['p50']:.1f} ms wall "
        f"({first['cpu_s']['p50']:.1f} ms CPU; query density build "
        f"{first['build_s']['p50']:.1f} + rank {first['rank_s']['p50']:.1f} ms); "
        f"{report['minor_page_faults_per_new_shot']:.0f} minor page faults per shot; "
        f"repeated p50 {report['repeated_ms']['p50']:.1f} ms, max "
        f"{report['repeated_ms']['max']:.1f} ms; resident {report['resident_mb']:.0f} MB; load "
        f"{load:.1f} -> {os.getloadavg()[0]:.1f}"
    )
    out = {
        "what": "in-process PushService (no DDS), shipped model, RO+3OE, cylinder shots, "
        "requests in a worker thread",
        "command": command,
        "memory_settings": memory,
        "machine": machine(load_average_1min=[load, os.getloadavg()[0]]),
        "results": report,
    }
    write_report(args.out, out, "bench_first_request")


if __name__ == "__main__":
    main()
