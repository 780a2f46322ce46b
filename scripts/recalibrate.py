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

``--worlds nominal,perturbed`` makes the validation shapes' pushes in both worlds (the
perturbed world's hidden physics, views and depth noise: ``docs/perturbed_world.md``) and
fits on all of them, so that the density also covers a world whose physics is not the
simulator's nominal one; the shipped model's calibration is fitted so:

    PYTHONPATH=$PWD python scripts/recalibrate.py --shapes all --worlds nominal,perturbed \
        --workers 2

``--context-bandwidth KEY=VALUE`` (repeatable) first sets one of the improved predictors'
bandwidths (a ``MotionBandwidths`` field of ``settings.motion.context_bandwidths``, chosen
on validation shapes with ``scripts/extra_object_check.py``), then refits the calibration
for it; the model's ``.json`` report and ``.tuning.json`` record say so:

    PYTHONPATH=$PWD python scripts/recalibrate.py --context-bandwidth object_sigma=0.03 \
        --shapes all --worlds nominal,perturbed --workers 2

``--predictor ro`` fits the improved RO's own calibration (``ModelSettings.ro_calibration``,
with ``--actions`` its widening) on RO's predictions instead of RO+3OE's.

    PYTHONPATH=$PWD python scripts/recalibrate.py --predictor ro --workers 2
    PYTHONPATH=$PWD python scripts/recalibrate.py --predictor ro --actions --workers 2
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
    parser.add_argument("--predictor", choices=("ro3oe", "ro"), default="ro3oe",
                        help="whose calibration: RO+3OE's (shared by RO+5OE) or RO's")  # fmt: skip
    parser.add_argument("--validation", type=Path,
                        default=ROOT / "build/datasets/validation_set.npz")  # fmt: skip
    parser.add_argument("--tune-pushes", type=int, default=120, help="as `train`'s flag")
    parser.add_argument("--shape-contacts", type=int, default=4, help="as `train`'s flag")
    parser.add_argument("--seed", type=int, default=0, help="as `train`'s flag")
    parser.add_argument("--shapes", choices=("package", "all"), default="package",
                        help="validation shapes of the shape pushes: the package's (as "
                        "`train`) or all, with examples/validation_objects")  # fmt: skip
    parser.add_argument("--worlds", default="nominal",
                        help="the shape pushes' worlds: nominal,perturbed")  # fmt: skip
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--actions", action="store_true",
                        help="fit the widening at untrained actions instead")  # fmt: skip
    parser.add_argument("--action-validation", type=Path,
                        default=ROOT / "build/datasets/action_validation_set.npz")  # fmt: skip
    parser.add_argument("--action-pushes", type=int, default=400,
                        help="validation pushes for the widening (with --actions)")  # fmt: skip
    parser.add_argument("--context-bandwidth", action="append", default=[], metavar="KEY=VALUE",
                        help="set an improved predictors' bandwidth first, e.g. "
                        "object_sigma=0.03 (repeatable)")  # fmt: skip
    args = parser.parse_args()
    out = args.out or args.model
    t0 = time.perf_counter()
    options = RunOptions(workers=args.workers)
    model = load_model(args.model)
    from validation_shapes import bandwidth_pairs

    rechosen = bandwidth_pairs(parser, "--context-bandwidth", args.context_bandwidth)
    if rechosen:
        if args.actions:
            parser.error("--context-bandwidth refits the calibration: run it without --actions")
        model = _with_context_bandwidths(model, rechosen)
    key = "calibration" if args.predictor == "ro3oe" else "ro_calibration"
    if args.actions:
        if not args.action_validation.exists():
            parser.error(
                f"no action validation set at {args.action_validation} (make it "
                "with `pioneer-push collect --validation-set --action-range --seed 1`)"
            )
        from pioneer_push_predictor.training.actions import calibrate_untrained_actions

        tuned, record = calibrate_untrained_actions(
            model, load_push_set(args.action_validation), args.action_pushes, args.seed,
            options, args.predictor,
        )  # fmt: skip
        density = "density" if args.predictor == "ro3oe" else "ro_density"
        info = {**tuned.info}
        info["action_models"] = {**info.get("action_models", {}), density: record["chosen"]}
        tuned = replace(tuned, info=info)
        summary = {"model": str(out), **record}
        report_update = {"action_models": {density: record["chosen"]}}
        tuning_update = {"actions": {density: record}}
    else:
        if not args.validation.exists():
            parser.error(f"no validation set at {args.validation} (make it with `make model`)")
        shapes = []
        for world in args.worlds.split(","):
            made = shape_pushes(model, _shapes(args.shapes), contacts_per_link=args.shape_contacts,
                                seed=args.seed, options=options, world=world)  # fmt: skip
            shapes += made if world == "nominal" else [
                replace(sp, name=f"{sp.name} ({world})") for sp in made
            ]  # fmt: skip
        tuned, record = recalibrate_model(
            model, load_push_set(args.validation), args.tune_pushes, args.seed, options, shapes,
            args.predictor,
        )  # fmt: skip
        tuning = {**tuned.info.get("tuning", {}), key: record["chosen"]}
        tuned = replace(tuned, info={**tuned.info, "tuning": tuning})
        summary = {"model": str(out), key: record["chosen"], "calibrated": record["calibrated"],
                   "uncalibrated": record["uncalibrated"]}  # fmt: skip
        report_update = {"tuning": {key: record}}
        tuning_update = {key: record}
        if rechosen:
            context = asdict(tuned.settings.motion.context_bandwidths)
            tuning_update["context_rechosen"] = {
                "bandwidths": rechosen, "chosen": context,
                "how": "scripts/extra_object_check.py on validation shapes (RESULTS.md)",
            }  # fmt: skip
            report = out.with_suffix(".json")
            if report.exists():  # the report's motion settings, their context bandwidths new
                motion = json.loads(report.read_text(encoding="utf-8"))["settings"]["motion"]
                report_update["settings"] = {"motion": {**motion, "context_bandwidths": context}}
    save_model(tuned, out)
    calibration = getattr(tuned.settings, key)
    report_update["settings"] = {**report_update.get("settings", {}), key: asdict(calibration)}
    _update_json(out.with_suffix(".json"), report_update)
    _update_json(out.with_name(out.stem + ".tuning.json"), tuning_update)
    print(json.dumps({**summary, "seconds": round(time.perf_counter() - t0, 1)}, indent=2))
    return 0


def _with_context_bandwidths(model, values: dict):
    """``model`` with its improved predictors' bandwidths replaced by ``values`` and the
    action models' familiarity references stored for them."""
    from pioneer_push_predictor.learning import with_known_supports

    motion = model.settings.motion
    bandwidths = replace(motion.context_bandwidths, **values)
    settings = replace(model.settings, motion=replace(motion, context_bandwidths=bandwidths))
    return with_known_supports(replace(model, settings=settings))


def _shapes(which: str) -> list[str] | None:
    """The validation shapes of the shape pushes: None for the package's (``train``'s
    default), else those and ``examples/validation_objects`` (never a test object)."""
    if which == "package":
        return None
    from validation_shapes import validation_object_files

    return validation_object_files()


def _update_json(path: Path, update: dict) -> None:
    """Merge ``update`` into the JSON object at ``path`` one level deep (nothing when
    there is no such file)."""
    if not path.exists():
        return
    data = json.loads(path.read_text(encoding="utf-8"))
    for k, v in update.items():
        if isinstance(v, dict) and isinstance(data.get(k), dict):
            data[k].update(v)
        else:
            data[k] = v
    path.write_text(json.dumps(data, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    raise SystemExit(main())
