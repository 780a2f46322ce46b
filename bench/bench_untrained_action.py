"""The first request of an untrained action, with and without preparing the model first.

A model with action-conditioned motion models (``pioneer-push train --action-data …``)
computes each motion model's familiarity reference on first use. ``PushService.prepare``
(which ``predictor_node`` calls at start-up) does that before any request. This bench
builds the service twice on one synthetic box shot — without and with ``prepare`` — and
times the first request of an untrained action (0.15 m/s, −15°/s, 2 s; front link,
RO+3OE) and then another untrained one (0.07 m/s, +7°/s, 3 s). One core (BLAS threads 1);
wall seconds.

    PYTHONPATH=$PWD python bench/bench_untrained_action.py --model build/act/actions2.npz
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from pioneer_push_predictor.geometry import make_pose, quat_from_yaw  # noqa: E402
from pioneer_push_predictor.learning import DEFAULT_BUDGET, PushPredictor, load_model  # noqa: E402
from pioneer_push_predictor.learning.synthetic import SYNTHETIC_CAMERA, box_shot  # noqa: E402
from pioneer_push_predictor.push_request import validate_request  # noqa: E402
from pioneer_push_predictor.push_service import PushService, ServiceSettings  # noqa: E402


def _request(v: float, w_deg: float, t: float):
    return validate_request(
        link="front", linear=[v, 0.0, 0.0], angular=[0.0, 0.0, float(np.deg2rad(w_deg))],
        duration=t, num_env_contacts=3, num_predictions=10, use_link_pose=False,
        link_pose=None,
    )  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", required=True, help="a model with action-conditioned models")
    parser.add_argument(
        "--out", type=Path, default=Path("bench/results/actions/first_request.json")
    )
    args = parser.parse_args()
    shot = box_shot(np.array([0.2, 0.3, 0.3]), make_pose([1.1, 0.15, 0.15], quat_from_yaw(-0.3)),
                    SYNTHETIC_CAMERA, rng=0)  # fmt: skip
    rows = {}
    for prepare in (False, True):
        service = PushService(PushPredictor(load_model(args.model), DEFAULT_BUDGET),
                              ServiceSettings(seed=0))  # fmt: skip
        spent = service.prepare() if prepare else 0.0
        service.set_features(shot, 1.0)
        t0 = time.perf_counter()
        service.predict(_request(0.15, -15.0, 2.0), 2.0)
        t1 = time.perf_counter()
        service.predict(_request(0.07, 7.0, 3.0), 2.0)
        t2 = time.perf_counter()
        rows["prepared" if prepare else "not_prepared"] = {
            "prepare_s": spent, "first_untrained_request_s": t1 - t0,
            "another_untrained_action_s": t2 - t1,
        }  # fmt: skip
        print(json.dumps({"prepare": prepare, **rows["prepared" if prepare else "not_prepared"]}))
    command = f"PYTHONPATH=$PWD python bench/bench_untrained_action.py --model {args.model}"
    out = {"command": command, "load_average": list(os.getloadavg()), "rows": rows}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
