"""``pioneer-push train``: a query-density training set → a model file.

``pioneer-push train --data TRAIN.npz --out model.npz [--max-pushes 500] [--seed 0]`` trains
on (at most ``--max-pushes`` of) the pushes, spread evenly over links and contacts. With
``--validation VAL.npz`` the motion bandwidths are then tuned on the validation set
(:mod:`pioneer_push_predictor.training.tune`) and the chosen ones written into the model;
the record of what was tried goes to ``<out>.tuning.json``.

``pioneer-push train --default`` is the one command behind the shipped model
(``pioneer_push_predictor/data/models/default.npz``): it makes the paper's training set
(seed 0) and validation set (seed 1) under ``--data-dir`` (reusing them when present),
trains on 500 pushes with seed 0, adds a curved model set trained on 500 pushes of the
training cylinder (its training set made the same way, seed 0; ``--curved-data`` does this
for any model), tunes on the validation set and writes the model with a ``default.json``
beside it.

Any twist and duration (:mod:`pioneer_push_predictor.learning.actions`): ``--action-data
SET.npz`` (``collect --training-set --action-range``) adds action-conditioned motion models
learned from that set (at most ``--action-pushes``, default 4,000) beside the discrete
ones; ``--action-validation VAL.npz`` (``collect --validation-set --action-range --seed
1``) then tunes their action bandwidths (``--action-tune-pushes`` pushes, the record under
``actions`` in ``<out>.tuning.json``). With ``--base-model M.npz`` and no ``--data`` the
action models are added to that model as it is (its contact models, settings and discrete
models kept). ``--tuning-from`` a model with action-conditioned models takes their action
bandwidths too (unless ``--action-validation`` tunes them). ``--default --action-range``
makes both sets under ``--data-dir`` as well and ships an action-conditioned default model.

``pioneer-push train --bags DIR [DIR …] --out model.npz [--base-model M.npz] [--link auto]``
trains on pushes recorded in rosbag2 bags (each DIR a bag or a folder of bags; see
:mod:`pioneer_push_predictor.training.bags`): the contact models come from the base model
(default the shipped one), the motion models from the bags' pushes. Every push skipped is
printed with its reason (also when none is usable); ``<out>.json`` lists the bags, the
pushes used and those skipped with the reason for each. ``--cmd-vel-topic``,
``--odom-topic`` and ``--cloud-topic`` name a robot's topics (defaults ``/cmd_vel``,
``/odom``, ``/camera/depth/points``); ``cmd_vel`` may be ``Twist`` or ``TwistStamped``.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

from pioneer_push_predictor.commands.push_topics import add_topic_arguments, push_topics
from pioneer_push_predictor.commands.run_options import add_run_arguments, run_options


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--data", type=Path, help="training set (.npz, `collect --training-set`)")
    parser.add_argument("--validation", type=Path, help="validation set: tune bandwidths on it")
    parser.add_argument(
        "--tuning-from",
        type=Path,
        help="take the bandwidths and the density calibration of this (tuned) model "
        "instead of tuning (e.g. smaller training sets with the shipped model's tuning)",
    )
    parser.add_argument(
        "--curved-data",
        type=Path,
        help="training set of a curved object (a cylinder): a second model set in the same "
        "file, chosen per push by the improved predictors where the surface looks curved",
    )
    parser.add_argument("--out", type=Path, help="model file to write (.npz)")
    parser.add_argument(
        "--max-pushes",
        type=int,
        default=None,
        help="train on at most this many pushes (paper: 100, 200, 500)",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--tune-pushes", type=int, default=120, help="validation pushes used for tuning"
    )
    parser.add_argument(
        "--shape-contacts",
        type=int,
        default=4,
        help="contacts per link on each validation shape for the density calibration "
        "(0: calibrate on the validation set alone)",
    )
    parser.add_argument(
        "--default",
        action="store_true",
        help="make the shipped default model (datasets, training, tuning)",
    )
    parser.add_argument(
        "--data-dir",
        type=Path,
        default=Path("build/datasets"),
        help="where --default keeps its datasets",
    )
    actions = parser.add_argument_group("any twist and duration: action-conditioned models")
    actions.add_argument(
        "--action-data", type=Path, help="training set over an action range (.npz)"
    )
    actions.add_argument(
        "--action-validation", type=Path, help="validation set over the range: tune on it"
    )
    actions.add_argument(
        "--action-pushes", type=int, default=None, help="at most this many action pushes"
    )
    actions.add_argument(
        "--action-tune-pushes", type=int, default=120, help="validation pushes for tuning"
    )
    actions.add_argument(
        "--action-range",
        action="store_true",
        help="with --default: also make and train on the action-range sets",
    )
    add_run_arguments(parser)
    parser.add_argument(
        "--bags",
        type=Path,
        nargs="+",
        help="train the motion models on the pushes in these bags (a bag or a folder of bags)",
    )
    parser.add_argument(
        "--base-model",
        type=Path,
        default=None,
        help="with --bags: the model whose contact models are kept (default: the shipped one);"
        " with --action-data and no --data: the model the action models are added to",
    )
    parser.add_argument(
        "--link",
        choices=("auto", "front", "side", "side_right"),
        default="auto",
        help="with --bags: the pushing link (auto: the one nearest the object at the start)",
    )
    parser.add_argument(
        "--max-link-gap",
        type=float,
        default=None,
        help="with --bags: skip pushes whose link starts farther than this from the object (m)",
    )
    add_topic_arguments(parser.add_argument_group("with --bags: the robot's topic names"))


def _tune(model, validation_path: Path, args, out: Path):
    from dataclasses import replace

    from pioneer_push_predictor.experiments import load_push_set
    from pioneer_push_predictor.training import tune_model

    validation = load_push_set(validation_path)
    shapes = None if args.shape_contacts else []
    if args.shape_contacts:
        from pioneer_push_predictor.experiments import shape_pushes

        shapes = shape_pushes(model, contacts_per_link=args.shape_contacts, seed=args.seed,
                              options=run_options(args))  # fmt: skip
    tuned, record = tune_model(
        model, validation, args.tune_pushes, seed=args.seed, options=run_options(args),
        shapes=shapes,
    )  # fmt: skip
    info = {
        **tuned.info,
        "tuning": {
            "paper": record["paper"]["chosen"],
            "context": record["context"]["chosen"],
            "calibration": record["calibration"]["chosen"],
            "validation": record["validation"],
            "record": out.name.replace(".npz", ".tuning.json"),
        },
    }
    return replace(tuned, info=info), record


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from pioneer_push_predictor.experiments import (
        ACTION_TRAINING_PLAN,
        ACTION_VALIDATION_PLAN,
        CURVED_TRAINING_PLAN,
        TRAINING_PLAN,
        VALIDATION_PLAN,
        load_push_set,
        make_push_set,
        save_push_set,
    )
    from pioneer_push_predictor.learning import ModelFileError, save_model
    from pioneer_push_predictor.training import (
        DEFAULT_MAX_PUSHES,
        TrainingError,
        default_model_path,
        train_from_push_set,
    )

    command = "pioneer-push train " + shlex.join(sys.argv[2:] if len(sys.argv) > 2 else [])
    if args.bags:
        return _run_bags(args, command)
    if args.action_data is not None and args.data is None and not args.default:
        return _run_add_actions(args, command)
    try:
        if args.default:
            args.data_dir.mkdir(parents=True, exist_ok=True)
            data = args.data_dir / "training_set.npz"
            validation = args.data_dir / "validation_set.npz"
            curved = args.data_dir / "training_cylinder_set.npz"
            sets = (
                (data, TRAINING_PLAN, 0),
                (validation, VALIDATION_PLAN, 1),
                (curved, CURVED_TRAINING_PLAN, 0),
            )
            if args.action_range:
                args.action_data = args.data_dir / "action_training_set.npz"
                args.action_validation = args.data_dir / "action_validation_set.npz"
                sets += (
                    (args.action_data, ACTION_TRAINING_PLAN, 0),
                    (args.action_validation, ACTION_VALIDATION_PLAN, 1),
                )
            for path, plan, seed in sets:
                if not path.exists():
                    print(f"making {path} (seed {seed})", file=sys.stderr)
                    save_push_set(make_push_set(plan, seed, run_options(args)), path, plan, seed)
            args.data, args.validation, args.curved_data = data, validation, curved
            args.out = args.out or default_model_path()
            args.max_pushes = args.max_pushes or DEFAULT_MAX_PUSHES
            command = "pioneer-push train --default" + (
                " --action-range" if args.action_range else ""
            )
        if args.data is None or args.out is None:
            print("error: give --data and --out (or --default)", file=sys.stderr)
            return 2
        if args.out.suffix != ".npz":
            print(f"error: --out must end in .npz, got {args.out}", file=sys.stderr)
            return 2
        push_set = load_push_set(args.data)
        model = train_from_push_set(
            push_set, args.max_pushes, args.seed, info={"command": command}
        )
        if args.curved_data is not None:
            curved_model = train_from_push_set(
                load_push_set(args.curved_data), args.max_pushes, args.seed, model.settings
            )
            model = replace(model, curved=curved_model)
        if args.action_data is not None:
            model = _add_actions(model, args)
        tuning = None
        if args.tuning_from is not None:
            from pioneer_push_predictor.learning import (
                action_models,
                load_model,
                with_action_bandwidths,
            )
            from pioneer_push_predictor.training import adopt_tuning

            source = load_model(args.tuning_from)
            model = adopt_tuning(model, source)
            tuned_actions = action_models(source.motion_models)
            if tuned_actions and args.action_validation is None:
                bandwidths = tuned_actions[0].action_bandwidths
                motions = with_action_bandwidths(model.motion_models, bandwidths)
                model = replace(model, motion_models=motions)
        elif args.validation is not None:
            model, tuning = _tune(model, args.validation, args, args.out)
        if args.action_validation is not None:
            model, action_tuning = _tune_actions(model, args, args.out)
            tuning = {**(tuning or {}), "actions": action_tuning}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        save_model(model, args.out)
    except (TrainingError, ModelFileError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    report = {
        "model": str(args.out),
        "dataset": str(args.data),
        "train_pushes": model.info["train_pushes"],
        "seed": model.seed,
        "command": command,
        "settings": _settings(model),
    }
    if tuning is not None:
        tuning_path = args.out.with_name(args.out.stem + ".tuning.json")
        tuning_path.write_text(json.dumps(tuning, indent=2) + "\n", encoding="utf-8")
        report["tuning"] = {"record": str(tuning_path)}
        for key in ("paper", "context", "actions"):
            if key in tuning:
                report["tuning"][key] = tuning[key]["chosen"]
        if "calibration" in tuning:
            report["tuning"]["calibration"] = tuning["calibration"]
    if "action_models" in model.info:
        report["action_models"] = model.info["action_models"]
    args.out.with_suffix(".json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(json.dumps({k: report[k] for k in ("model", "train_pushes", "seed")}, indent=2))
    return 0


#: Action pushes the action-conditioned models train on by default (the action-range
#: training set's 4,000).
DEFAULT_ACTION_PUSHES = 4000


def _add_actions(model, args):
    """``model`` with action-conditioned motion models from ``--action-data`` (and its
    curved set unchanged)."""
    from pioneer_push_predictor.experiments import load_push_set
    from pioneer_push_predictor.training.actions import add_action_models

    pushes = args.action_pushes or DEFAULT_ACTION_PUSHES
    return add_action_models(model, load_push_set(args.action_data), pushes, args.seed)


def _tune_actions(model, args, out: Path):
    from dataclasses import replace

    from pioneer_push_predictor.experiments import load_push_set
    from pioneer_push_predictor.training.actions import tune_action_bandwidths

    tuned, record = tune_action_bandwidths(
        model, load_push_set(args.action_validation), args.action_tune_pushes, seed=args.seed,
        options=run_options(args),
    )  # fmt: skip
    info = {**tuned.info}
    info["action_models"] = {**info.get("action_models", {}), "tuning": record["chosen"],
                             "record": out.name.replace(".npz", ".tuning.json")}  # fmt: skip
    return replace(tuned, info=info), record


def _run_add_actions(args: argparse.Namespace, command: str) -> int:
    """``train --action-data SET [--action-validation VAL] [--base-model M] --out OUT``."""
    from dataclasses import replace

    from pioneer_push_predictor.learning import ModelFileError, load_model, save_model
    from pioneer_push_predictor.training import TrainingError, default_model_path

    if args.out is None or args.out.suffix != ".npz":
        print(f"error: give --out ending in .npz, got {args.out}", file=sys.stderr)
        return 2
    base_path = args.base_model or default_model_path()
    try:
        base = load_model(base_path)
        model = _add_actions(base, args)
        model = replace(model, info={**model.info, "command": command,
                                     "base_model": str(base_path)})  # fmt: skip
        tuning = None
        if args.action_validation is not None:
            model, tuning = _tune_actions(model, args, args.out)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        save_model(model, args.out)
    except (TrainingError, ModelFileError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    report = {
        "model": str(args.out),
        "base_model": str(base_path),
        "seed": model.seed,
        "command": command,
        "action_models": model.info["action_models"],
    }
    if tuning is not None:
        tuning_path = args.out.with_name(args.out.stem + ".tuning.json")
        tuning_path.write_text(json.dumps({"actions": tuning}, indent=2) + "\n", "utf-8")
        report["tuning"] = {"record": str(tuning_path), "actions": tuning["chosen"]}
    args.out.with_suffix(".json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    print(json.dumps({k: report[k] for k in ("model", "base_model", "action_models")}, indent=2))
    return 0


def _settings(model) -> dict:
    from dataclasses import asdict

    return asdict(model.settings)


def _run_bags(args: argparse.Namespace, command: str) -> int:
    """``train --bags``: base model's contact models, motion models from the bags."""
    from tqdm import tqdm

    from pioneer_push_predictor.learning import ModelFileError, load_model, save_model
    from pioneer_push_predictor.training import (
        MAX_LINK_GAP,
        TrainingError,
        default_model_path,
        train_from_bags,
        training_pushes_from_bags,
    )

    if args.out is None or args.out.suffix != ".npz":
        print(f"error: --bags needs --out ending in .npz, got {args.out}", file=sys.stderr)
        return 2
    base_path = args.base_model or default_model_path()
    gap = MAX_LINK_GAP if args.max_link_gap is None else args.max_link_gap
    link = None if args.link == "auto" else args.link
    bar = tqdm(desc="bag pushes", unit="push", leave=False)

    def warn(line: str) -> None:
        bar.clear()
        print(f"warning: {line}", file=sys.stderr)

    try:
        base = load_model(base_path)
        found = training_pushes_from_bags(
            args.bags,
            link=link,
            links=tuple(base.contact_models),
            topics=push_topics(args),
            max_link_gap=gap,
            seed=args.seed,
            progress=bar.update,
            warn=warn,
        )
        bar.close()
        for s in found.skipped:  # before training: also when no push is usable
            why = f"{s.reason.value}: {s.detail}" if s.detail else s.reason.value
            print(f"skipped {s.bag} push {s.index}: {why}", file=sys.stderr)
        summary = found.summary()
        if not found.pushes:
            n, bags = summary["pushes_found"], len(summary["bags"])
            why = (
                f"none of the {n} pushes found in {bags} bag(s) is usable (reasons above)"
                if n
                else f"no pushes in {bags} bag(s): no run of non-zero commands on "
                f"{push_topics(args).cmd_vel}"
            )
            print(f"error: {why}", file=sys.stderr)
            return 1
        info = {
            "command": command,
            "base_model": str(base_path),
            "bags": [str(b) for b in summary["bags"]],
            "train_pushes": summary["pushes_used"],
            "pushes_skipped": summary["pushes_skipped"],
        }
        model = train_from_bags(base, found.pushes, args.seed, info)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        save_model(model, args.out)
    except (TrainingError, ModelFileError, ValueError) as err:
        bar.close()
        print(f"error: {err}", file=sys.stderr)
        return 1
    report = {
        "model": str(args.out),
        "base_model": str(base_path),
        "train_pushes": summary["pushes_used"],
        "seed": model.seed,
        "command": command,
        "settings": _settings(model),
        "link": args.link,
        "max_link_gap_m": gap,
        **summary,
    }
    args.out.with_suffix(".json").write_text(json.dumps(report, indent=2) + "\n", encoding="utf-8")
    keys = ("model", "train_pushes", "pushes_skipped", "skipped_by_reason", "seed")
    print(json.dumps({k: report[k] for k in keys}, indent=2))
    return 0
