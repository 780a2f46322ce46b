"""Fit a tuned model's density calibration again, on the pushes ``make model`` fits it on.

``pioneer-push train --default`` tunes the bandwidths and then fits the density calibration
(``training.tune.tune_model``); the bandwidths do not depend on the calibration, so a model
whose calibration alone should change (a new calibration form) needs only the last step:
the same validation pushes (``--tune-pushes`` of the validation set, ``--seed``) and the
same validation-shape pushes (``--shape-contacts`` per link). This script runs that step
on a model file, writes the model back (or to ``--out``) and updates the calibration in
its ``.json`` report and ``.tuning.json`` record beside it.

    PYTHONPATH=$PWD python scripts/recalibrate.py --workers 2
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict, replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import RunOptions, load_push_set, shape_pushes
    from pioneer_push_predictor.learning import load_model, save_model
    from pioneer_push_predictor.training import recalibrate_model

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=shipped_model_path(), help="tuned model")
    parser.add_argument("--out", type=Path, help="where to write it (default: --model)")
    parser.add_argument("--validation", type=Path,
                        default=ROOT / "build/datasets/validation_set.npz")  # fmt: skip
    parser.add_argument("--tune-pushes", type=int, default=120, help="as `train`'s flag")
    parser.add_argument("--shape-contacts", type=int, default=4, help="as `train`'s flag")
    parser.add_argument("--seed", type=int, default=0, help="as `train`'s flag")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    out = args.out or args.model
    t0 = time.perf_counter()
    options = RunOptions(workers=args.workers)
    model = load_model(args.model)
    if not args.validation.exists():
        parser.error(f"no validation set at {args.validation} (make it with `make model`)")
    shapes = shape_pushes(
        model, contacts_per_link=args.shape_contacts, seed=args.seed, options=options
    )
    validation = load_push_set(args.validation)
    tuned, record = recalibrate_model(
        model, validation, args.tune_pushes, args.seed, options, shapes
    )
    tuning = {**tuned.info.get("tuning", {}), "calibration": record["chosen"]}
    tuned = replace(tuned, info={**tuned.info, "tuning": tuning})
    save_model(tuned, out)
    for path, update in (
        (out.with_suffix(".json"), lambda d: d.setdefault("tuning", {}).update(
            calibration=record)),
        (out.with_name(out.stem + ".tuning.json"), lambda d: d.update(calibration=record)),
    ):  # fmt: skip
        if path.exists():
            data = json.loads(path.read_text(encoding="utf-8"))
            update(data)
            path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    print(json.dumps({"model": str(out), "calibration": asdict(tuned.settings.calibration),
                      "calibrated": record["calibrated"], "uncalibrated": record["uncalibrated"],
                      "seconds": round(time.perf_counter() - t0, 1)}, indent=2))  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
