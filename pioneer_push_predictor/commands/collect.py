"""``pioneer-push collect``: simulated pushes → a dataset file (``.npz``).

Contacts: each of ``--contacts`` placements picks a face of the object (uniformly among
:func:`~pioneer_push_predictor.sim.placement.contact_faces`) and a random object yaw, and
puts ``--link`` flat against the face's middle (the paper's training set-up); each is
pushed ``--rollouts`` times per action with friction sampled in ``--friction``. Every
rollout has its own seed drawn from ``--seed``, so the result does not depend on
``--workers``.

The dataset file (``.npz``, a :class:`~pioneer_push_predictor.experiments.PushDataset`,
keys in docs/interfaces.md) gets a summary JSON beside it (the same path with ``.json``).

Query-density contacts (the paper's training set, §V-A): ``--training-set`` (1,500 front +
1,000 side pushes on the training cube from one shot, 100 feasible contacts per link, 5
repeats, seed default 0) and ``--validation-set`` (two other cube poses, 1,000 pushes; use
another seed, e.g. 1) make the paper's sets; ``--query-density`` does the same for
``--object``/``--link``/``--contacts``/``--rollouts`` from one shot of that object. Contacts
are then drawn from the query density of the link's contact model (learned from the shot
with the link in full contact with the face the camera sees best) and the actions are the
link's action set (front: straight, ±10°/s; side: straight, +10°/s) instead of
``--yaw-rates``. Those datasets also carry the shots' features and contact poses
(:data:`pioneer_push_predictor.experiments.SHOT_KEYS`; ``face_index`` −1), which
``pioneer-push train`` needs.

``--action-range`` (with one of those three) draws each contact's actions from a range
instead: ``--actions-per-contact`` actions per contact (default 20 for the training set, 8
for the validation set), each pushed once (``--query-density``: ``--rollouts`` times),
speed and duration log-uniform, turn rate uniform in ``--speed-range`` (m/s),
``--turn-range`` (deg/s) and
``--duration-range`` (s); defaults 0.05–0.30 m/s, −20…+20°/s, 1–6 s (the side link only
turns left: its turn range is the non-negative part). ``--training-set --action-range``
(2,000 front + 2,000 side pushes) and ``--validation-set --action-range`` (800) are what
``pioneer-push train --action-data … --action-validation …`` trains and tunes the
action-conditioned motion models on.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from pioneer_push_predictor.commands import run_options as options


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--object", default="training_cube", help="library name or object file")
    parser.add_argument("--link", default="front", help="front, side or side_right")
    parser.add_argument("--contacts", type=int, default=10, help="robot placements")
    parser.add_argument("--rollouts", type=int, default=4, help="pushes per placement and action")
    parser.add_argument("--speed", type=float, default=0.1, help="forward speed (m/s)")
    parser.add_argument(
        "--yaw-rates",
        type=float,
        nargs="+",
        default=[0.0],
        metavar="DEG_S",
        help="yaw rates of the actions (deg/s); the paper: 0 10 -10",
    )
    parser.add_argument("--duration", type=float, default=4.0, help="seconds per push")
    from pioneer_push_predictor.sim import DEFAULT_FRICTION_RANGE

    parser.add_argument("--friction", type=float, nargs=2, metavar=("LO", "HI"),
                        default=list(DEFAULT_FRICTION_RANGE), help="friction range")  # fmt: skip
    parser.add_argument("--sample-dt", type=float, default=0.1, help="trajectory sampling (s)")
    options.add_run_arguments(parser)
    parser.add_argument("--out", type=Path, required=True, help="dataset file (.npz)")
    parser.add_argument("--seed", type=int, default=0)
    options.add_world_argument(
        parser, "hidden physics of the pushes (the query-density sets also get its shots)"
    )
    ranges = parser.add_argument_group("actions drawn from a range (with --action-range)")
    ranges.add_argument(
        "--action-range",
        action="store_true",
        help="draw each contact's actions from a range (with --training-set, "
        "--validation-set or --query-density)",
    )
    ranges.add_argument("--actions-per-contact", type=int, default=None, help="drawn actions")
    ranges.add_argument("--speed-range", type=float, nargs=2, default=None, metavar=("LO", "HI"))
    ranges.add_argument(
        "--turn-range", type=float, nargs=2, default=None, metavar=("LO", "HI"), help="deg/s"
    )
    ranges.add_argument(
        "--duration-range", type=float, nargs=2, default=None, metavar=("LO", "HI"), help="s"
    )
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument(
        "--query-density",
        action="store_true",
        help="contacts from the query density on one shot of --object",
    )
    mode.add_argument(
        "--training-set",
        action="store_true",
        help="the paper's training set (2,500 pushes on the training cube)",
    )
    mode.add_argument(
        "--validation-set",
        action="store_true",
        help="the validation set (1,000 pushes, other cube poses)",
    )


def _pair(values) -> tuple[float, float] | None:
    return None if values is None else (values[0], values[1])


def _run_query_density(args: argparse.Namespace) -> int:
    import math
    from dataclasses import replace

    from pioneer_push_predictor.experiments import (
        ACTION_TRAINING_PLAN,
        ACTION_VALIDATION_PLAN,
        TRAINING_PLAN,
        VALIDATION_PLAN,
        ExperimentError,
        make_push_set,
        save_push_set,
    )
    from pioneer_push_predictor.learning import LearningError

    ranged = args.action_range
    if args.training_set:
        plan = ACTION_TRAINING_PLAN if ranged else TRAINING_PLAN
    elif args.validation_set:
        plan = ACTION_VALIDATION_PLAN if ranged else VALIDATION_PLAN
    else:
        plan = replace(
            ACTION_TRAINING_PLAN if ranged else TRAINING_PLAN,
            obj=args.object,
            links=(args.link,),
            contacts_per_link=args.contacts,
            repeats=args.rollouts,
        )
    plan = replace(plan, friction_range=tuple(args.friction), world=args.world)
    try:
        if ranged:
            turn = None if args.turn_range is None else tuple(map(math.radians, args.turn_range))
            plan = plan.with_action_bounds(
                _pair(args.speed_range), _pair(turn), _pair(args.duration_range)
            )
            if args.actions_per_contact is not None:
                plan = replace(plan, actions_per_contact=args.actions_per_contact)
            if plan.actions_per_contact < 1:
                print("error: --actions-per-contact must be at least 1", file=sys.stderr)
                return 2
    except LearningError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    try:
        summary = save_push_set(
            make_push_set(plan, args.seed, options.run_options(args)), args.out, plan, args.seed
        )
    except (ExperimentError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(json.dumps(summary, indent=2))
    print(f"wrote {summary['pushes']} pushes to {args.out}")
    return 0


def run(args: argparse.Namespace) -> int:
    if args.query_density or args.training_set or args.validation_set:
        return _run_query_density(args)
    if args.action_range:
        print(
            "error: --action-range needs --training-set, --validation-set or --query-density",
            file=sys.stderr,
        )
        return 2
    from pioneer_push_predictor.experiments import CollectError, CollectPlan, collect

    try:
        plan = CollectPlan(
            obj=args.object,
            link=args.link,
            contacts=args.contacts,
            rollouts=args.rollouts,
            speed=args.speed,
            yaw_rates_deg=args.yaw_rates,
            duration=args.duration,
            friction_range=tuple(args.friction),
            sample_dt=args.sample_dt,
            world=args.world,
        )
        dataset = collect(plan, args.seed, options.run_options(args))
        summary = dataset.save(args.out)
    except (CollectError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(json.dumps(summary, indent=2))
    print(f"wrote {summary['pushes']} pushes to {args.out}")
    return 0
