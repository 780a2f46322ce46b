"""Fit a tuned model's density calibration again, on the pushes ``make model`` fits it on.

``pioneer-push train --default`` tunes the bandwidths and then fits the density calibration
(``training.tune.tune_model``); the bandwidths do not depend on the calibration, so a model
whose calibration alone should change (a new calibration form) needs only the last step:
the same validation pushes (``--tune-pushes`` of the validation set, ``--seed``) and the
same validation-shape pushes (``--shape-contacts`` per link). This script runs that step
on a model file, writes the model back (or to ``--out``) and updates the calibration in
its ``.json`` report and ``.tuning.json`` record beside it.

    PYTHONPATH=$PWD python scripts/recalibrate.py --workers 2

With ``--actions`` it fits instead (and only) how much wider the density is at actions no
discrete model was trained on, on ``--action-validation`` (a validation set over the
action range, ``pioneer-push collect --validation-set --action-range --seed 1``): what
``pioneer-push train --action-validation`` does after tuning the action bandwidths. Run it
after a recalibration, which keeps the old widening.

    PYTHONPATH=$PWD python scripts/recalibrate.py --actions --workers 2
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
    parser.add_argument("--actions", action="store_true",
                        help="fit the widening at untrained actions instead")  # fmt: skip
    parser.add_argument("--action-validation", type=Path,
                        default=ROOT / "build/datasets/action_validation_set.npz")  # fmt: skip
    parser.add_argument("--action-pushes", type=int, default=400,
                        help="validation pushes for the widening (with --actions)")  # fmt: skip
    args = parser.parse_args()
    out = args.out or args.model
    t0 = time.perf_counter()
    options = RunOptions(workers=args.workers)
    model = load_model(args.model)
    if args.actions:
        return _actions(args, model, out, options, t0)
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
        (out.with_suffix(".json"), lambda d: (d.setdefault("tuning", {}).update(
            calibration=record), d.setdefault("settings", {}).update(
            calibration=asdict(tuned.settings.calibration)))),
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


def _actions(args, model, out: Path, options, t0: float) -> int:
    """``--actions``: fit the widening at untrained actions, write the model and records."""
    from pioneer_push_predictor.experiments import load_push_set
    from pioneer_push_predictor.learning import save_model
    from pioneer_push_predictor.training.actions import calibrate_untrained_actions

    if not args.action_validation.exists():
        print(f"error: no action validation set at {args.action_validation} (make it with "
              "`pioneer-push collect --validation-set --action-range --seed 1`)")  # fmt: skip
        return 2
    validation = load_push_set(args.action_validation)
    tuned, record = calibrate_untrained_actions(
        model, validation, args.action_pushes, args.seed, options
    )
    info = {**tuned.info}
    info["action_models"] = {**info.get("action_models", {}), "density": record["chosen"]}
    tuned = replace(tuned, info=info)
    save_model(tuned, out)
    for path, update in (
        (out.with_suffix(".json"), lambda d: (d.setdefault("action_models", {}).update(
            density=record["chosen"]), d.setdefault("settings", {}).update(
            calibration=asdict(tuned.settings.calibration)))),
        (out.with_name(out.stem + ".tuning.json"), lambda d: d.setdefault("actions", {}).update(
            density=record)),
    ):  # fmt: skip
        if path.exists():
            data = json.loads(path.read_text(encoding="utf-8"))
            update(data)
            path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")
    print(json.dumps({"model": str(out), **record, "seconds": round(time.perf_counter() - t0, 1)},
                     indent=2))  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
