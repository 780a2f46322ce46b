"""The cost of the round and rectangular reconstructions: one physics prediction with the
shipped reconstruction (round footprints as cylinders, rectangular tops as rectangles)
and with neither (the traced polygon, a 32-gon for a circle), taking turns on the same
queries (this machine's speed drifts).

``bench_physics.py``'s nominal-world queries (the training cube and cylinder and a tall
box; both links; the straight and the turning push), ``--repeats`` rounds, the first
dropped (compilation); CPU seconds (``time.process_time``) per prediction, and the median
of the per-query ratio. Writes JSON.

    PYTHONPATH=$PWD python bench/bench_physics_round.py
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_physics import _queries  # noqa: E402

from pioneer_push_predictor.predictors.physics import PhysicsPredictor, PhysicsSettings  # noqa: E402
from pioneer_push_predictor.reconstruction import ReconstructionSettings  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "physics_round.json"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    plain = replace(ReconstructionSettings(), round_residual=0.0, box_fill=2.0)
    variants = {
        "shipped": PhysicsPredictor(PhysicsSettings()),
        "polygons only": PhysicsPredictor(PhysicsSettings(reconstruction=plain)),
    }
    queries = _queries("nominal", 0)
    times: dict[str, list[float]] = {k: [] for k in variants}
    for rep in range(args.repeats):
        for query in queries:
            for name, predictor in variants.items():
                t0 = time.process_time()
                predictor.predict(query, np.random.default_rng(rep))
                if rep > 0:
                    times[name].append(time.process_time() - t0)
    rows = {
        k: {"cpu_s_median": float(np.median(v)), "cpu_s_p90": float(np.percentile(v, 90)),
            "n": len(v)}
        for k, v in times.items()
    }  # fmt: skip
    ratio = np.asarray(times["shipped"]) / np.asarray(times["polygons only"])
    result = {
        "load_average": list(os.getloadavg()),
        "rows": rows,
        "ratio_median": float(np.median(ratio)),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
