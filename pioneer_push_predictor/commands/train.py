"""``pioneer-push train``: a query-density training set (or recorded bags) → a model file.

``--data TRAIN.npz --out M.npz [--validation VAL.npz]`` trains (and tunes: the record goes to
``<out>.tuning.json``); ``--default`` makes the shipped model
(``pioneer_push_predictor/data/models/default.npz``) with its datasets under ``--data-dir``;
``--action-data`` (``collect --training-set --action-range``) adds action-conditioned motion
models, to ``--base-model`` when there is no ``--data``; without ``--data``, ``--curved-data``
trains ``--base-model``'s curved set again and ``--extra-data`` its extra object's kernels,
everything else kept; ``--bags DIR [DIR …]``
trains the motion models on pushes recorded in rosbag2 bags (every push skipped is printed
with its reason). What each run does: :mod:`pioneer_push_predictor.training.pipeline`.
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
    parser.add_argument("--tuning-from", type=Path,
                        help="take the bandwidths and the density calibration of this (tuned) "
                        "model instead of tuning (e.g. smaller training sets with the shipped "
                        "model's tuning)")  # fmt: skip
    parser.add_argument("--curved-data", type=Path,
                        help="training set of a curved object (a cylinder): a second model set "
                        "in the same file, which the improved predictors choose on round shots "
                        "(without --data: replaces --base-model's curved set, all else "
                        "kept)")  # fmt: skip
    parser.add_argument("--extra-data", type=Path, nargs="+", metavar="SET",
                        help="an extra object's (a long box's) training set [and action-range "
                        "set]: its pushes join the flat set's kernels for the improved "
                        "predictors (without --data: replaces --base-model's)")  # fmt: skip
    parser.add_argument("--out", type=Path, help="model file to write (.npz)")
    parser.add_argument("--max-pushes", type=int, default=None,
                        help="train on at most this many pushes "
                        "(paper: 100, 200, 500)")  # fmt: skip
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tune-pushes", type=int, default=120,
                        help="validation pushes used for tuning")  # fmt: skip
    parser.add_argument("--shape-contacts", type=int, default=4,
                        help="contacts per link on each validation shape for the density "
                        "calibration (0: calibrate on the validation set alone)")  # fmt: skip
    parser.add_argument("--default", action="store_true",
                        help="make the shipped default model (datasets, training, "
                        "tuning)")  # fmt: skip
    parser.add_argument("--data-dir", type=Path, default=Path("build/datasets"),
                        help="where --default keeps its datasets")  # fmt: skip
    actions = parser.add_argument_group("any twist and duration: action-conditioned models")
    actions.add_argument("--action-data", type=Path,
                         help="training set over an action range (.npz)")  # fmt: skip
    actions.add_argument("--action-validation", type=Path,
                         help="validation set over the range: tune on it")  # fmt: skip
    actions.add_argument("--action-pushes", type=int, default=None,
                         help="at most this many action pushes")  # fmt: skip
    actions.add_argument("--action-tune-pushes", type=int, default=120,
                         help="validation pushes for tuning")  # fmt: skip
    actions.add_argument("--action-range", action="store_true",
                         help="with --default: also make and train on the action-range "
                         "sets")  # fmt: skip
    add_run_arguments(parser)
    parser.add_argument("--bags", type=Path, nargs="+",
                        help="train the motion models on the pushes in these bags (a bag or a "
                        "folder of bags)")  # fmt: skip
    parser.add_argument("--base-model", type=Path, default=None,
                        help="with --bags: the model whose contact models are kept (default: "
                        "the shipped one); with --action-data, --curved-data or --extra-data "
                        "and no --data: the model they change")  # fmt: skip
    parser.add_argument("--link", choices=("auto", "front", "side", "side_right"), default="auto",
                        help="with --bags: the pushing link (auto: the one nearest the object "
                        "at the start)")  # fmt: skip
    parser.add_argument("--max-link-gap", type=float, default=None,
                        help="with --bags: skip pushes whose link starts farther than this from "
                        "the object (m)")  # fmt: skip
    add_topic_arguments(parser.add_argument_group("with --bags: the robot's topic names"))


def _err(line: str) -> None:
    print(line, file=sys.stderr)


def _inputs(args: argparse.Namespace):
    """The options' :class:`~pioneer_push_predictor.training.pipeline.TrainingInputs`."""
    from dataclasses import fields

    from pioneer_push_predictor.training.pipeline import TrainingInputs

    return TrainingInputs(**{f.name: getattr(args, f.name) for f in fields(TrainingInputs)})


def run(args: argparse.Namespace) -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.learning import ModelFileError
    from pioneer_push_predictor.training import TrainingError
    from pioneer_push_predictor.training.pipeline import make_default_sets, train_model_file

    command = "pioneer-push train " + shlex.join(sys.argv[2:] if len(sys.argv) > 2 else [])
    if args.bags:
        return _run_bags(args, command)
    given = any(x is not None for x in (args.action_data, args.curved_data, args.extra_data))
    if given and args.data is None and not args.default:
        return _run_on_base(args, command)
    inputs, out = _inputs(args), args.out
    try:
        if args.default:
            sets = make_default_sets(args.data_dir, args.action_range, run_options(args), _err)
            inputs, out = sets.training_inputs(inputs), out or shipped_model_path()
            command = "pioneer-push train --default" + " --action-range" * args.action_range
        if inputs.data is None or out is None or out.suffix != ".npz":
            _err(f"error: give --data and --out ending in .npz (or --default), got {out}")
            return 2
        report = train_model_file(inputs, out, command, run_options(args))
    except (TrainingError, ModelFileError, ValueError) as err:
        _err(f"error: {err}")
        return 1
    print(json.dumps({k: report[k] for k in ("model", "train_pushes", "seed")}, indent=2))
    return 0


def _run_on_base(args: argparse.Namespace, command: str) -> int:
    """``train --action-data SET [--action-validation VAL]``, ``--curved-data SET`` or
    ``--extra-data SET``, each ``[--base-model M] --out OUT``: the base model with
    action-conditioned models added, its curved set trained again, or its extra object's
    kernels (re)placed."""
    from pioneer_push_predictor.learning import ModelFileError
    from pioneer_push_predictor.training import TrainingError
    from pioneer_push_predictor.training import pipeline as p

    if args.out is None or args.out.suffix != ".npz":
        print(f"error: give --out ending in .npz, got {args.out}", file=sys.stderr)
        return 2
    inputs, base = _inputs(args), args.base_model
    try:
        if args.action_data is not None:
            report = p.add_actions_file(inputs, args.out, command, base, run_options(args))
            keys: tuple[str, ...] = ("model", "base_model", "action_models")
        elif args.curved_data is not None:
            report = p.replace_curved_file(inputs, args.out, command, base)
            keys = ("model", "curved")
        else:
            report = p.add_extra_object_file(inputs, args.out, command, base)
            keys = ("model", "extra_object")
    except (TrainingError, ModelFileError, ValueError) as err:
        _err(f"error: {err}")
        return 1
    print(json.dumps({k: report[k] for k in keys}, indent=2))
    if args.action_data is None:
        print("the density calibration was fitted before this change: refit it with "
              "scripts/recalibrate.py", file=sys.stderr)  # fmt: skip
    return 0


def _run_bags(args: argparse.Namespace, command: str) -> int:
    """``train --bags``: base model's contact models, motion models from the bags."""
    from tqdm import tqdm

    from pioneer_push_predictor.learning import ModelFileError
    from pioneer_push_predictor.training import MAX_LINK_GAP, TrainingError
    from pioneer_push_predictor.training.pipeline import (
        BagTrainingInputs,
        find_bag_pushes,
        train_bags_file,
    )

    if args.out is None or args.out.suffix != ".npz":
        print(f"error: --bags needs --out ending in .npz, got {args.out}", file=sys.stderr)
        return 2
    gap = MAX_LINK_GAP if args.max_link_gap is None else args.max_link_gap
    link = None if args.link == "auto" else args.link
    inputs = BagTrainingInputs(
        tuple(args.bags), args.base_model, link, gap, push_topics(args), args.seed
    )
    bar = tqdm(desc="bag pushes", unit="push", leave=False)

    def warn(line: str) -> None:
        bar.clear()
        print(f"warning: {line}", file=sys.stderr)

    try:
        base, found = find_bag_pushes(inputs, progress=bar.update, warn=warn)
        bar.close()
        for s in found.skipped:  # before training: also when no push is usable
            why = f"{s.reason.value}: {s.detail}" if s.detail else s.reason.value
            print(f"skipped {s.bag} push {s.index}: {why}", file=sys.stderr)
        report = train_bags_file(inputs, base, found, args.out, command)
    except (TrainingError, ModelFileError, ValueError) as err:
        bar.close()
        _err(f"error: {err}")
        return 1
    keys = ("model", "train_pushes", "pushes_skipped", "skipped_by_reason", "seed")
    print(json.dumps({k: report[k] for k in keys}, indent=2))
    return 0
