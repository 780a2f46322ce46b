"""Does fitting the density calibration on more validation shapes calibrate unseen shapes
better? A held-out check, on validation shapes only.

One draw of the calibration's pushes (the validation set's cube pushes and
``--shape-contacts`` contacts per link on every validation shape: the package's four and
``examples/validation_objects``), predicted by the shipped model's improved RO+3OE
(``--predictor ro``: RO) with the raw Laplace covariances. The examples' shapes are split
into two halves (alternately, by name); for each half the calibration is fitted twice and
scored on the *other* half, shapes neither fit saw:

- ``package``: on the cube pushes and the package's shapes (how ``train`` fits it);
- ``package+half``: on those and the half's shapes.

With ``--fit-seed S`` the two fits (the package's shapes alone, and every shape) are also
made on a second draw (seed ``S``) and scored on every group of the first: the cube's
validation pushes, the package's shapes and the examples' (``across_draws``), which
shows what the wider fit costs where the contacts are familiar.

Writes ``shapes_check.json`` (RO: ``shapes_check_ro.json``) under ``--out``: per fold and
fit, the calibration and mean NLL, cover50 and cover90 on the held-out half, in total and
per shape.

    PYTHONPATH=$PWD python scripts/calibration_shapes_check.py --seed 1 --fit-seed 0 --workers 2
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict
from pathlib import Path

from calibration_check import add_calibration_arguments, draw, fit, score
from validation_shapes import example_validation_objects

ROOT = Path(__file__).resolve().parent.parent


def stem_draw(model, validation, shapes: list[str], args, seed: int, options) -> list[dict]:
    """One draw of the calibration's pushes (seed ``seed``) on ``shapes``
    (:func:`calibration_check.draw`), each push's group its shape's file stem."""
    rows = draw(model, validation, seed, args.shape_contacts, args.pushes, options,
                args.predictor, shapes)  # fmt: skip
    return [{**r, "group": Path(r["group"]).stem} for r in rows]


def main() -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import RunOptions, load_push_set, validation_objects
    from pioneer_push_predictor.learning import load_model

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--fit-seed", type=int, default=None,
                        help="also fit on a draw of this seed, scored on every group")  # fmt: skip
    add_calibration_arguments(parser, shape_contacts=4)
    parser.add_argument("--predictor", choices=("ro3oe", "ro"), default="ro3oe")
    args = parser.parse_args()
    t0 = time.perf_counter()
    options = RunOptions(workers=args.workers)
    model = load_model(shipped_model_path())
    package = [str(p) for p in validation_objects()]
    examples = example_validation_objects()
    validation = load_push_set(args.validation)
    rows = stem_draw(model, validation, [*package, *examples], args, args.seed, options)
    stems = [Path(e).stem for e in examples]
    halves = (stems[0::2], stems[1::2])
    base = [r for r in rows if r["group"] not in stems]
    out: dict = {
        "command": "PYTHONPATH=$PWD python scripts/calibration_shapes_check.py "
        f"--seed {args.seed} --shape-contacts {args.shape_contacts} --pushes {args.pushes} "
        f"--workers {args.workers} --predictor {args.predictor}"
        + (f" --fit-seed {args.fit_seed}" if args.fit_seed is not None else ""),
        "halves": [list(h) for h in halves],
        "folds": [],
    }
    for k, half in enumerate(halves):
        held = [r for r in rows if r["group"] in halves[1 - k]]
        fold: dict = {"fitted_with": list(half), "scored_on": list(halves[1 - k])}
        extended = base + [r for r in rows if r["group"] in half]
        for name, fitted_on in (("package", base), ("package+half", extended)):
            cal = fit(fitted_on, familiarity=True, tails=True)
            fold[name] = {
                "calibration": asdict(cal),
                "fitted_pushes": len(fitted_on),
                "held_out": score(held, cal),
                "per_shape": {
                    g: score([r for r in held if r["group"] == g], cal) for g in halves[1 - k]
                },
            }
        out["folds"].append(fold)
    if args.fit_seed is not None:
        other = stem_draw(model, validation, [*package, *examples], args, args.fit_seed, options)
        package_stems = {Path(p).stem for p in package}

        def group(r: dict) -> str:
            if r["group"] == "validation_cube":
                return "cube"
            return "package" if r["group"] in package_stems else "examples"

        fits = {"package": [r for r in other if group(r) != "examples"], "all": other}
        out["across_draws"] = {
            name: {g: score([r for r in rows if group(r) == g], cal)
                   for g in ("cube", "package", "examples")}
            for name, fitted in fits.items()
            for cal in [fit(fitted, familiarity=True, tails=True)]
        }  # fmt: skip
    out["minutes"] = round((time.perf_counter() - t0) / 60.0, 1)
    args.out.mkdir(parents=True, exist_ok=True)
    name = "shapes_check.json" if args.predictor == "ro3oe" else "shapes_check_ro.json"
    (args.out / name).write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    for fold in out["folds"]:
        print(f"scored on {', '.join(fold['scored_on'])}:")
        for name in ("package", "package+half"):
            t = fold[name]["held_out"]
            low = min(v["cover90"] for v in fold[name]["per_shape"].values())
            print(f"  {name:13s} nll {t['nll']:.2f} cover50 {t['cover50']:.2f} cover90 "
                  f"{t['cover90']:.2f} (lowest shape {low:.2f})")  # fmt: skip
    for name, groups in out.get("across_draws", {}).items():
        cells = "; ".join(f"{g} cover90 {v['cover90']:.2f} nll {v['nll']:.2f}"
                          for g, v in groups.items())  # fmt: skip
        print(f"fitted on seed {args.fit_seed}, {name}: {cells}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
