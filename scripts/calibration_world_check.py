"""Should the density be fitted on perturbed-world pushes too? A held-out check on
validation shapes.

Two independent draws (``--seeds``) of the calibration's pushes, as ``scripts/recalibrate.py
--shapes all`` makes them: the validation set's cube pushes and ``--shape-contacts``
contacts per link on every validation shape in the nominal world, and the same shapes'
pushes in the perturbed world (hidden physics, views and depth noise no predictor knows),
predicted by the shipped model's improved RO+3OE with the raw Laplace covariances and
their checks. On each draw the calibration is fitted twice — on the nominal pushes (as
``train`` fits it) and on the nominal and perturbed pushes together — and scored on the
*other* draw: cover50, cover90 and mean NLL of the nominal cube pushes, the nominal shape
pushes and the perturbed shape pushes. Writes ``worlds.json`` under ``--out``.

    PYTHONPATH=$PWD python scripts/calibration_world_check.py --workers 2
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict
from pathlib import Path

from calibration_check import add_calibration_arguments, as_row, fit, score
from validation_shapes import validation_object_files

ROOT = Path(__file__).resolve().parent.parent


def world_rows(model, validation, shapes: list[str], seed: int, args, options) -> dict:
    """One draw's predictions: ``{"nominal_cube", "nominal_shapes", "perturbed_shapes"}``,
    each a list of rows as :func:`calibration_check.draw` gives them."""
    from pioneer_push_predictor.experiments import shape_pushes
    from pioneer_push_predictor.training.tune import _validation_run

    ctx = model.settings.motion.context_bandwidths
    out: dict = {}
    for world in ("nominal", "perturbed"):
        made = shape_pushes(model, shapes, contacts_per_link=args.shape_contacts, seed=seed,
                            options=options, world=world)  # fmt: skip
        with _validation_run(model, validation, args.pushes, seed, options, made) as val:
            if world == "nominal":
                out["nominal_cube"] = _rows(val.results(ctx, "ro3oe"))
            out[f"{world}_shapes"] = _rows(val.shape_results(ctx, "ro3oe"))
    return out


def _rows(results) -> list[dict]:
    return [as_row("", r) for r in results if r.d_norm is not None]


def main() -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import RunOptions, load_push_set
    from pioneer_push_predictor.learning import load_model

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs=2, default=(0, 1))
    add_calibration_arguments(parser, shape_contacts=4)
    args = parser.parse_args()
    t0 = time.perf_counter()
    options = RunOptions(workers=args.workers)
    model = load_model(shipped_model_path())
    validation = load_push_set(args.validation)
    shapes = validation_object_files()
    draws = {s: world_rows(model, validation, shapes, s, args, options) for s in args.seeds}
    out: dict = {
        "command": "PYTHONPATH=$PWD python scripts/calibration_world_check.py "
        f"--seeds {args.seeds[0]} {args.seeds[1]} --shape-contacts {args.shape_contacts} "
        f"--pushes {args.pushes} --workers {args.workers}",
        "folds": [],
    }
    for fit_on, score_on in (args.seeds, args.seeds[::-1]):
        rows = draws[fit_on]
        nominal = rows["nominal_cube"] + rows["nominal_shapes"]
        both = nominal + rows["perturbed_shapes"]
        for name, fitted in (("nominal", nominal), ("nominal+perturbed", both)):
            cal = fit(fitted, True, True)
            scores = {g: score(r, cal) for g, r in draws[score_on].items()}
            out["folds"].append({"fitted_on": fit_on, "pushes": name, "scored_on": score_on,
                                 "calibration": asdict(cal), "held_out": scores})  # fmt: skip
            print(f"seed {fit_on} {name:18s} → seed {score_on}: " + "; ".join(
                f"{g} cover50 {s['cover50']:.2f} cover90 {s['cover90']:.2f} nll {s['nll']:.2f}"
                for g, s in scores.items()))  # fmt: skip
    out["minutes"] = round((time.perf_counter() - t0) / 60.0, 1)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "worlds.json").write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
