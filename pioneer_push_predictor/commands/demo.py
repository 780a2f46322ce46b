"""``pioneer-push demo``: the main job — the whole node chain on objects it never saw.

Starts ``fake_pioneer_driver``, ``pointcloud_node``, ``predictor_node`` (the shipped model,
or ``--model``) and ``push_executor`` as ``pioneer-push bringup`` does; for each object and
action it resets the world, asks ``/predict_push``, executes the push through
``execute_push`` and computes the paper's baseline for it
(:mod:`pioneer_push_predictor.ros.demo` tells the steps).

Prints a table of the errors (``d_lin``, ``d_ang = 1 − (q·q')²``,
``d_norm = d_ang/2 + d_lin/(2L)``, ``L = 0.4`` m; :mod:`pioneer_push_predictor.metrics`)
of the best prediction and the baseline, writes one top-view picture per push (as the
paper's Fig. 3) and ``summary.json`` into ``--out``. Node logs go to ``--out``/nodes.log.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pioneer_push_predictor.commands.run_options import add_world_argument

#: The push names (``pioneer_push_predictor.evaluation.push_outcome.NAMED_ACTIONS``); any
#: ``V:W_DEG:T`` is a push too.
ACTION_CHOICES = ("straight", "left", "right")
DEFAULT_OBJECTS = ("rounded_triangular_prism", "cylinder")
DEFAULT_ACTIONS = ("straight", "left")


def _push_name(text: str) -> str:
    """``--actions`` item: a push name or ``V:W_DEG:T``, checked."""
    from pioneer_push_predictor.evaluation.push_outcome import parse_action_name

    try:
        parse_action_name(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    return text


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=int, default=0, help="seed of poses, friction, noise")
    parser.add_argument("--out", type=Path, default=Path("demo_out"), help="output folder")
    parser.add_argument(
        "--objects", nargs="+", default=list(DEFAULT_OBJECTS), metavar="OBJECT",
        help="library names or object files (default: the rounded triangular prism and the "
        "cylinder, neither seen in training)",
    )  # fmt: skip
    parser.add_argument(
        "--actions", nargs="+", default=list(DEFAULT_ACTIONS), type=_push_name,
        metavar="PUSH",
        help="pushes per object: straight (0.1 m/s, 4 s), left/right (±10°/s) or any "
        "V:W_DEG:T (m/s, deg/s, s) inside the model's trained range, e.g. 0.15:7:3",
    )  # fmt: skip
    parser.add_argument(
        "--env-contacts", type=int, default=3, help="environment experts (0 = RO, 3 = RO+3OE)"
    )
    parser.add_argument("--model", type=Path, help="model file (default: the shipped model)")
    parser.add_argument("--json", action="store_true", help="print summary.json, not a table")
    parser.add_argument(
        "--predictor", default="",
        help="the predictor node's predictor by name (e.g. physics, hybrid; default: RO+kOE "
        "with --env-contacts)",
    )  # fmt: skip
    add_world_argument(parser, "the fake driver's hidden physics (drawn per reset)")


def run(args: argparse.Namespace) -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.evaluation.push_outcome import outcome_table
    from pioneer_push_predictor.sim import load_object
    from pioneer_push_predictor.sim.errors import SimError

    model = args.model if args.model is not None else shipped_model_path()
    if not model.is_file():
        print(
            f"demo: no model at {model}. The shipped model belongs there; train one "
            "(`pioneer-push collect`, `pioneer-push train`) and pass --model FILE",
            file=sys.stderr,
        )
        return 2
    try:
        specs = tuple(load_object(name) for name in args.objects)
    except (SimError, OSError, ValueError) as err:
        print(f"demo: {err} (see `pioneer-push objects`)", file=sys.stderr)
        return 2
    from pioneer_push_predictor.ros.demo import (
        DemoSettings,
        demo_summary,
        run_demo,
        write_summary,
    )
    from pioneer_push_predictor.ros.errors import RosError

    settings = DemoSettings(
        model=model, objects=specs, out=args.out, seed=args.seed, actions=tuple(args.actions),
        env_contacts=args.env_contacts, predictor=args.predictor, world=args.world,
    )  # fmt: skip
    # Progress goes to stderr with --json, so stdout stays machine-readable.
    progress = sys.stderr if args.json else sys.stdout
    try:
        outcomes = run_demo(settings, lambda line: print(f"demo: {line}", file=progress,
                                                         flush=True))  # fmt: skip
    except RosError as err:
        print(f"demo: {err}", file=sys.stderr)
        print(f"demo: the nodes' logs are in {settings.log_path}", file=sys.stderr)
        return 1
    summary = demo_summary(settings, outcomes)
    path = write_summary(settings, summary)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print()
        print(outcome_table(outcomes))
        print()
        for o in outcomes:
            print(f"picture: {o.picture}")
        print(f"summary: {path}")
    return 0
