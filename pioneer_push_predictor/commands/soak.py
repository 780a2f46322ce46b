"""``pioneer-push soak``: the whole chain under load for a while, with failures counted.

Runs :func:`pioneer_push_predictor.ros.soak.run_soak`: the chain as ``pioneer-push
bringup`` starts it (discovery limited to this machine), a bounded CPU hog (one busy loop
per core by default), ``--clients`` clients calling ``/predict_push`` and a scenario loop
(reset, fresh features, prediction, executed push) for ``--duration`` seconds. Writes
``soak.json``, ``soak.md`` and the nodes' log into ``--out``; exits 1 when a target is
missed (0 failed calls, ≥ 300 calls, ≥ 60 resets, ≥ 60 pushes, RSS growth ≤ 50 MB per
node, drift < 1 %; the counts scale with ``--duration`` below 600 s, or are set with
``--min-calls``, ``--min-resets``, ``--min-pushes``), 2 on bad arguments.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from pioneer_push_predictor.soak.settings import CLIENT_PERIOD_S, FULL_DURATION_S, WARM_UP_CYCLES


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--duration", type=float, default=FULL_DURATION_S,
                        help="seconds of load (default 600)")  # fmt: skip
    parser.add_argument("--clients", type=int, default=4, help="predict_push clients (4)")
    parser.add_argument("--client-period", type=float, default=CLIENT_PERIOD_S,
                        help=f"seconds between the starts of two calls of a client "
                             f"({CLIENT_PERIOD_S:g})")  # fmt: skip
    parser.add_argument("--hog-workers", type=int, default=os.cpu_count() or 2,
                        help="busy loops of the CPU hog (default: one per core)")  # fmt: skip
    parser.add_argument("--push-duration", type=float, default=2.0,
                        help="seconds each executed push holds its twist (default 2)")  # fmt: skip
    parser.add_argument("--model", type=Path, help="model file (default: the shipped model)")
    parser.add_argument("--seed", type=int, default=0, help="seed of objects, poses, requests")
    parser.add_argument("--out", type=Path, default=Path("soak_out"), help="output folder")
    parser.add_argument("--warm-up", type=int, default=WARM_UP_CYCLES,
                        help=f"scenario cycles before memory is first measured "
                             f"({WARM_UP_CYCLES})")  # fmt: skip
    parser.add_argument("--min-calls", type=int,
                        help="predict_push calls to reach (default: 300, scaled down for "
                             "runs shorter than 600 s)")  # fmt: skip
    parser.add_argument("--min-resets", type=int, help="resets to reach (default: 60, scaled)")
    parser.add_argument("--min-pushes", type=int,
                        help="executed pushes to reach (default: 60, scaled)")  # fmt: skip


def run(args: argparse.Namespace) -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.soak import SoakError
    from pioneer_push_predictor.soak.settings import SoakSettings

    try:
        settings = SoakSettings(
            duration=args.duration, clients=args.clients, hog_workers=args.hog_workers,
            push_duration=args.push_duration, model=args.model, seed=args.seed, out=args.out,
            warm_up=args.warm_up, client_period=args.client_period, min_calls=args.min_calls,
            min_resets=args.min_resets, min_pushes=args.min_pushes,
        )  # fmt: skip
    except SoakError as err:
        print(f"soak: {err}", file=sys.stderr)
        return 2
    model = args.model if args.model is not None else shipped_model_path()
    if not model.is_file():
        print(f"soak: no model at {model} (pass --model FILE)", file=sys.stderr)
        return 2
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # loopback only, children too
    args.out.mkdir(parents=True, exist_ok=True)

    from pioneer_push_predictor.ros.soak import run_soak

    command = " ".join(["pioneer-push soak", *sys.argv[2:]])
    try:
        report = run_soak(settings, model, command, say=_say)
    except SoakError as err:
        print(f"soak: {err}", file=sys.stderr)
        return 1
    (args.out / "soak.json").write_text(json.dumps(report.to_dict(), indent=2) + "\n")
    (args.out / "soak.md").write_text(report.markdown())
    print(report.markdown())
    print(f"soak: wrote {args.out / 'soak.json'} and {args.out / 'soak.md'}")
    return 0 if not report.misses() else 1


def _say(text: str) -> None:
    print(f"soak: {text}", flush=True)
