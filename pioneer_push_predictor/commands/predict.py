"""``pioneer-push predict``: call ``/predict_push`` and print the answer.

The role of ``ros2 service call`` for this package: one flag per request field
(docs/interfaces.md), a readable answer, or ``--json`` for scripts. Exit code 0 when the
predictor answered ``success: true``, 1 when it refused (the reason is printed), 2 when no
service answered.
"""

from __future__ import annotations

import argparse
import json
import math
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--link", default="", choices=["", "front", "side"], help="bumper link ('' = best of both)"
    )
    parser.add_argument("--vx", type=float, default=0.1, help="linear.x, m/s (default 0.1)")
    parser.add_argument(
        "--wz-deg", type=float, default=0.0, help="angular.z in degrees/s (paper: 0, +10, -10)"
    )
    parser.add_argument("--duration", type=float, default=4.0, help="seconds held (default 4)")
    parser.add_argument(
        "--env-contacts",
        type=int,
        default=None,
        help="object-environment experts: 0 = RO, 3 = RO+3OE, 5 = RO+5OE (default 3; with "
        "--predictor, that predictor's own)",
    )
    parser.add_argument(
        "--predictions", type=int, default=0, help="predictions to return (0 = 10)"
    )
    parser.add_argument(
        "--predictor",
        default="",
        help="the node's predictor by name (ro, ro3oe, ro5oe, baseline, physics, hybrid; "
        "default: the node's own)",
    )
    parser.add_argument(
        "--link-pose",
        type=float,
        nargs=7,
        metavar=("X", "Y", "Z", "QX", "QY", "QZ", "QW"),
        help="push from this link pose (odom) instead of the best query pose",
    )
    parser.add_argument("--service", default="/predict_push", help="service name")
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds to wait (default 60)")
    parser.add_argument("--json", action="store_true", help="print the answer as JSON")


def env_contacts(args: argparse.Namespace) -> int:
    """The request's ``num_env_contacts``: ``--env-contacts`` when given; else 0 with a
    named ``--predictor`` (the node reads 0 as "the predictor's own": a named ``baseline``,
    ``ro`` or ``physics`` refuses 3) and 3 (RO+3OE) without."""
    if args.env_contacts is not None:
        return max(args.env_contacts, 0)
    return 0 if args.predictor else 3


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from pioneer_push_predictor.ros.client import (
        format_answer,
        predict_once,
        predict_request,
        response_to_dict,
    )
    from pioneer_push_predictor.ros.errors import NoAnswerError

    request = predict_request(
        (args.vx, math.radians(args.wz_deg)),
        args.duration,
        link=args.link,
        num_env_contacts=env_contacts(args),
        num_predictions=max(args.predictions, 0),
        predictor=args.predictor,
        link_pose=None if args.link_pose is None else np.asarray(args.link_pose),
    )
    try:
        response = predict_once(request, args.service, args.timeout)
    except NoAnswerError:
        print(f"predict: no answer from {args.service} within {args.timeout:g} s "
              "(is `pioneer-push bringup` running?)", file=sys.stderr)  # fmt: skip
        return 2
    answer = response_to_dict(response)
    if args.json:
        print(json.dumps(answer, indent=2))
    else:
        print(format_answer(answer))
    return 0 if response.success else 1
