"""Does the density's widening at untrained actions generalise? A cross-check on validation.

Two validation sets over the action range (``pioneer-push collect --validation-set
--action-range``, seeds 1 and 2: the same training-cube shots, other contacts and
actions), each predicted by the shipped model's improved RO+3OE (``--predictor ro``: RO)
with the raw Laplace covariances
(:func:`~pioneer_push_predictor.training.actions.action_density_pushes`). The widening is
fitted on each and scored on the *other*: cover50, cover90 and mean NLL in total and per
travel band, beside the model's calibration without the widening. Only validation data
is used. Writes ``calibration_check.json`` (RO: ``calibration_check_ro.json``) under
``--out``.

    PYTHONPATH=$PWD python scripts/action_calibration_check.py --workers 2
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "build" / "datasets"


def main() -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import RunOptions, load_push_set
    from pioneer_push_predictor.learning import load_model
    from pioneer_push_predictor.training.actions import (
        ACTION_DENSITY_PUSHES,
        action_density_pushes,
        density_inputs,
    )
    from pioneer_push_predictor.training.calibrate import fit_action_scaling, score_action_density

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=shipped_model_path())
    parser.add_argument("--validation", type=Path, nargs=2, metavar=("FIRST", "SECOND"),
                        default=[DATA / "action_validation_set.npz",
                                 DATA / "action_validation_set_2.npz"],
                        help="two validation sets over the action range")  # fmt: skip
    parser.add_argument("--pushes", type=int, default=ACTION_DENSITY_PUSHES)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--predictor", choices=("ro3oe", "ro"), default="ro3oe")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "actions")
    args = parser.parse_args()
    for path in args.validation:
        if not path.exists():
            parser.error(f"no validation set at {path} (make it with `pioneer-push collect "
                         "--validation-set --action-range --seed N --out PATH`)")  # fmt: skip
    t0 = time.perf_counter()
    options = RunOptions(workers=args.workers)
    model = load_model(args.model)
    base = model.settings.calibration_for(0 if args.predictor == "ro" else 3)
    unit = replace(base, untrained_action_factor=1.0, untrained_travel_exponent=0.0)
    draws = []
    for path in args.validation:
        results, actions = action_density_pushes(
            model, load_push_set(path), args.pushes, args.seed, options, args.predictor
        )
        draws.append(density_inputs(results, actions))
    checks = []
    for fit_on, score_on in ((0, 1), (1, 0)):
        chosen, _ = fit_action_scaling(base, *draws[fit_on])
        checks.append({
            "fitted_on": str(args.validation[fit_on]),
            "scored_on": str(args.validation[score_on]),
            "chosen": {"untrained_action_factor": chosen.untrained_action_factor,
                       "untrained_travel_exponent": chosen.untrained_travel_exponent},
            "without_widening": score_action_density(unit, *draws[score_on]),
            "with_widening": score_action_density(chosen, *draws[score_on]),
        })  # fmt: skip
    record = {"model": str(args.model), "predictor": args.predictor, "pushes": args.pushes,
              "seed": args.seed,
              "checks": checks, "seconds": round(time.perf_counter() - t0, 1)}  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    suffix = "" if args.predictor == "ro3oe" else f"_{args.predictor}"
    path = args.out / f"calibration_check{suffix}.json"
    path.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    for c in checks:
        a, b = c["without_widening"], c["with_widening"]
        print(f"fit on {Path(c['fitted_on']).name}, scored on {Path(c['scored_on']).name}: "
              f"factor {c['chosen']['untrained_action_factor']:.2f}, exponent "
              f"{c['chosen']['untrained_travel_exponent']:.2f}; cover50 {a['cover50']:.2f} → "
              f"{b['cover50']:.2f}, cover90 {a['cover90']:.2f} → {b['cover90']:.2f}, "
              f"nll {a['nll']:.2f} → {b['nll']:.2f}")  # fmt: skip
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
