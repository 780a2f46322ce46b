"""Does the familiarity-dependent density calibration generalise? A cross-check on validation.

Two independent draws of the calibration's pushes (the validation set's pushes and the
validation shapes' pushes, seeds ``--seeds``), each predicted by the shipped model's
improved RO+3OE (``--predictor ro``: RO) with the raw Laplace covariances. On each draw
the calibration is fitted three times — one scale for all (``familiarity=False``), with
the familiarity gain, and with the gain and a heavy tail (the shipped form) — and scored
on the *other* draw: mean NLL, cover50 and cover90 in total and per shape. Only
validation data is used. Writes ``check.json`` (RO: ``check_ro.json``) under ``--out``.

    PYTHONPATH=$PWD python scripts/calibration_check.py --workers 2
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
#: The calibration forms compared: name, familiarity gain, tail.
VARIANTS = (("one_scale", False, False), ("familiarity", True, False),
            ("familiarity_tails", True, True))  # fmt: skip


def draw(
    model, validation, seed: int, contacts: int, pushes: int, options, predictor: str = "ro3oe",
    objects: list[str] | None = None,
) -> list[dict]:  # fmt: skip
    """One draw of validation predictions: group, truth, means, log-likelihoods, Laplace
    covariances and deficit of every push the predictor answered; ``objects``: the
    validation shapes (default: the package's)."""
    from pioneer_push_predictor.experiments import shape_pushes
    from pioneer_push_predictor.training.tune import _validation_run

    shapes = shape_pushes(model, objects, contacts_per_link=contacts, seed=seed, options=options)
    ctx = model.settings.motion.context_bandwidths
    with _validation_run(model, validation, pushes, seed, options, shapes) as val:
        results = [("validation_cube", r) for r in val.results(ctx, predictor)]
        names = [sp.name for sp in shapes for _ in sp.pushes]
        results += list(zip(names, val.shape_results(ctx, predictor), strict=True))
    return [as_row(g, r) for g, r in results if r.d_norm is not None]


def as_row(group: str, r) -> dict:
    """One answered validation prediction (a ``ValidationResult`` with a density) as the
    fits and scores here take it."""
    return {"group": group, "truth": r.truth, "means": r.means, "ll": r.log_likelihoods,
            "laplace": r.laplace, "deficit": r.deficit, "model_set": r.model_set,
            "check": r.check, "d_norm": float(r.d_norm[0])}  # fmt: skip


def score(rows: list[dict], cal) -> dict:
    from pioneer_push_predictor.metrics import PlanarMixture, score_density

    s = []
    for i, r in enumerate(rows):
        cov = cal.check_inflation(r["check"]) * cal.apply(r["laplace"], r["deficit"])
        mix = PlanarMixture.from_predictions(r["means"], r["ll"], cov, cal.tail)
        s.append(score_density(mix, r["truth"], rng=i))
    return {
        "pushes": len(rows),
        "cover50": float(np.mean([x.cover50 for x in s])),
        "cover90": float(np.mean([x.cover90 for x in s])),
        "nll": float(np.mean([x.nll for x in s])),
    }


def fit(rows: list[dict], familiarity: bool, tails: bool):
    from pioneer_push_predictor.training import fit_calibration

    cal, _ = fit_calibration([r["truth"] for r in rows], [r["means"] for r in rows],
                             [r["ll"] for r in rows], [r["laplace"] for r in rows],
                             [r["deficit"] for r in rows], familiarity=familiarity,
                             tails=tails, checks=[r["check"] for r in rows])  # fmt: skip
    return cal


def add_calibration_arguments(parser: argparse.ArgumentParser, shape_contacts: int) -> None:
    """The options every calibration check shares: ``--shape-contacts`` (contacts per link
    on each validation shape), ``--pushes`` and ``--validation`` (the validation set),
    ``--workers`` and ``--out``."""
    parser.add_argument("--shape-contacts", type=int, default=shape_contacts)
    parser.add_argument("--pushes", type=int, default=120, help="validation-set pushes")
    parser.add_argument("--validation", type=Path,
                        default=ROOT / "build/datasets/validation_set.npz")  # fmt: skip
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "calibration")


def main() -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import RunOptions, load_push_set
    from pioneer_push_predictor.learning import load_model

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs=2, default=(0, 1))
    add_calibration_arguments(parser, shape_contacts=5)
    parser.add_argument("--predictor", choices=("ro3oe", "ro"), default="ro3oe",
                        help="whose predictions (ro: written to check_ro.json)")  # fmt: skip
    args = parser.parse_args()
    t0 = time.perf_counter()
    options = RunOptions(workers=args.workers)
    model = load_model(shipped_model_path())
    validation = load_push_set(args.validation)
    draws = [draw(model, validation, s, args.shape_contacts, args.pushes, options,
                  args.predictor) for s in args.seeds]  # fmt: skip
    out: dict = {"command": "PYTHONPATH=$PWD python scripts/calibration_check.py "
                 f"--seeds {args.seeds[0]} {args.seeds[1]} --shape-contacts "
                 f"{args.shape_contacts} --pushes {args.pushes} --workers {args.workers}"
                 f" --predictor {args.predictor}",
                 "checks": []}  # fmt: skip
    for a, b in ((0, 1), (1, 0)):
        check: dict = {"fitted_on_seed": args.seeds[a], "scored_on_seed": args.seeds[b]}
        for name, familiarity, tails in VARIANTS:
            cal = fit(draws[a], familiarity, tails)
            groups = sorted({r["group"] for r in draws[b]})
            check[name] = {
                "calibration": asdict(cal),
                "total": score(draws[b], cal),
                "per_group": {
                    g: score([r for r in draws[b] if r["group"] == g], cal) for g in groups
                },
            }
        out["checks"].append(check)
    out["draws"] = [
        {
            g: {
                "pushes": len(mine),
                "best_d_norm": float(np.mean([r["d_norm"] for r in mine])),
                "deficit_median": float(np.median([r["deficit"] for r in mine])),
                "model_sets": {m: sum(r["model_set"] == m for r in mine)
                               for m in sorted({r["model_set"] for r in mine})},
            }
            for g in sorted({r["group"] for r in rows})
            for mine in [[r for r in rows if r["group"] == g]]
        }
        for rows in draws
    ]  # fmt: skip
    out["minutes"] = round((time.perf_counter() - t0) / 60.0, 1)
    args.out.mkdir(parents=True, exist_ok=True)
    name = "check.json" if args.predictor == "ro3oe" else f"check_{args.predictor}.json"
    (args.out / name).write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    for check in out["checks"]:
        print(f"fitted on seed {check['fitted_on_seed']}, scored on {check['scored_on_seed']}:")
        for name, _, _ in VARIANTS:
            t = check[name]["total"]
            cyl = check[name]["per_group"].get("val_cylinder", {})
            print(
                f"  {name:18s} nll {t['nll']:.2f} cover50 {t['cover50']:.2f} cover90 "
                f"{t['cover90']:.2f}; val_cylinder cover90 {cyl.get('cover90', float('nan')):.2f}"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
