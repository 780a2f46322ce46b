"""``pioneer-push evaluate``: model(s) × objects → ``summary.json``, ``table.md``, plots.

The paper's protocol (§V; :mod:`pioneer_push_predictor.evaluation.protocol`).
``--model`` takes one or more comma-separated model files (e.g. the 100/200/500 study;
default: the shipped model); ``--objects`` library names or object files. ``--curved-model``
adds the flat + curved predictors ``ro_fc``/``ro3oe_fc`` (with the last ``--model``);
``--noise-scale`` multiplies the test shots' depth noise; ``--linear-only`` keeps only the
straight pushes (the paper's real-robot rows); ``--no-share-repeats`` predicts every repeat
separately (see :mod:`pioneer_push_predictor.evaluation.protocol`). ``--actions
V:W_DEG:T,...`` pushes with those actions (m/s, deg/s, s) instead of the links' action sets
(each link with those its trained range holds), and adds a table per action to
``table.md`` and ``action_rows`` to ``summary.json``: ``d_lin`` over the commanded travel
``v·T`` and ``d_norm`` normalised by each action's own length ``L = v·T``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pioneer_push_predictor.commands.run_options import (
    add_run_arguments,
    add_world_argument,
    physics_prior_argument,
    run_options,
)


def _csv(text: str) -> tuple[str, ...]:
    return tuple(s.strip() for s in text.split(",") if s.strip())


def parse_actions(text: str) -> tuple[tuple[float, float, float], ...]:
    """``V:W_DEG:T,...`` (m/s, deg/s, s) → ``((v, ω rad/s, T), ...)``; ``paper`` stands for
    the paper's five actions' three twists (0.1 m/s, 0 and ±10°/s, 4 s)."""
    import math

    from pioneer_push_predictor.evaluation.push_outcome import parse_twist

    out = []
    for item in _csv(text):
        if item == "paper":
            out += [(0.1, 0.0, 4.0), (0.1, math.radians(10.0), 4.0),
                    (0.1, math.radians(-10.0), 4.0)]  # fmt: skip
            continue
        try:
            out.append(parse_twist(item))
        except ValueError:
            msg = f"an action is V:W_DEG:T (m/s, deg/s, s), e.g. 0.15:-10:3; got {item!r}"
            raise argparse.ArgumentTypeError(msg) from None
    if not out:
        raise argparse.ArgumentTypeError("--actions needs at least one V:W_DEG:T")
    return tuple(out)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from pioneer_push_predictor.evaluation.protocol import PAPER_OBJECTS, PAPER_PREDICTORS
    from pioneer_push_predictor.predictors import predictor_names

    parser.add_argument(
        "--model",
        type=_csv,
        default=None,
        help="model file(s), comma-separated (default: the shipped model)",
    )
    parser.add_argument(
        "--objects",
        type=_csv,
        default=PAPER_OBJECTS,
        help="library names or object files, comma-separated",
    )
    parser.add_argument(
        "--predictors",
        type=_csv,
        default=PAPER_PREDICTORS,
        help=f"comma-separated from {', '.join(predictor_names())}",
    )
    parser.add_argument(
        "--curved-model", default="", help="model trained on a curved object (ro_fc, ro3oe_fc)"
    )
    parser.add_argument(
        "--noise-scale", type=float, default=1.0, help="multiplies the test shots' depth noise"
    )
    parser.add_argument(
        "--linear-only", action="store_true", help="straight pushes only (real-robot rows)"
    )
    parser.add_argument(
        "--no-share-repeats",
        dest="share_repeats",
        action="store_false",
        help="predict every repeat separately (default: once per query pose and action)",
    )
    parser.add_argument(
        "--actions",
        type=parse_actions,
        default=(),
        help="actions V:W_DEG:T (m/s, deg/s, s), comma-separated, e.g. 0.15:-10:3,0.07:7:2 "
        "('paper': the paper's; default: each link's action set)",
    )
    parser.add_argument("--links", type=_csv, default=("front", "side"))
    parser.add_argument("--query-poses", type=int, default=50, help="per link and object")
    parser.add_argument("--repeats", type=int, default=4, help="per action and query pose")
    parser.add_argument("--budget", default="default", help="predictor budget: default, paper")
    parser.add_argument("--seed", type=int, default=0)
    add_world_argument(parser, "hidden physics of the test pushes")
    parser.add_argument(
        "--physics-prior",
        type=physics_prior_argument,
        default="",
        metavar="WORLD_FILE",
        help="the physics and hybrid predictors draw their ensembles from this world file's "
        "hidden-physics ranges (default: the perturbed world's)",
    )
    add_run_arguments(parser)
    parser.add_argument("--out", type=Path, required=True, help="output directory")


def run(args: argparse.Namespace) -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.evaluation import (
        EvaluationError,
        EvaluationSettings,
        evaluate,
        write_report,
    )
    from pioneer_push_predictor.learning import ModelFileError, load_model

    models = args.model or (str(shipped_model_path()),)
    try:
        for path in models:
            load_model(path)  # refuse missing, damaged or other-version files up front
        settings = EvaluationSettings(
            objects=args.objects,
            predictors=args.predictors,
            links=args.links,
            query_poses=args.query_poses,
            repeats=args.repeats,
            seed=args.seed,
            budget=args.budget,
            models=tuple(str(m) for m in models),
            noise_scale=args.noise_scale,
            linear_only=args.linear_only,
            share_repeats=args.share_repeats,
            curved_model=str(args.curved_model),
            world=args.world,
            physics_prior=args.physics_prior,
            actions=args.actions,
        )
        objects, outcomes = evaluate(settings, run_options(args))
    except (EvaluationError, ModelFileError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    command = "pioneer-push evaluate " + " ".join(sys.argv[2:])
    table = write_report(args.out, settings, objects, outcomes, command)
    print(table.read_text(encoding="utf-8"))
    print(f"wrote {args.out / 'summary.json'}, table.md and plots")
    return 0
