"""``pioneer-push replay BAG``: publish a rosbag2 bag's messages with their original timing.

With ``--with-driver`` the fake driver stands in for the robot: one recorded push is
re-simulated from the bag's start state and the recorded, re-simulated and predicted final
object poses are compared (:mod:`pioneer_push_predictor.ros.replay_with_driver`).
"""

from __future__ import annotations

import argparse
import json
import sys

from pioneer_push_predictor.commands.push_topics import add_topic_arguments, push_topics

#: ``--clock`` without a value publishes /clock at this rate (as ``ros2 bag play``).
DEFAULT_CLOCK_HZ = 40.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "bag", metavar="BAG", help="bag folder (mcap or sqlite3), or one .mcap / .db3 file"
    )
    parser.add_argument("--rate", type=float, default=1.0, help="time scale (default 1.0)")
    parser.add_argument("--loop", action="store_true", help="replay until Ctrl-C")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", help="only these topics")
    parser.add_argument(
        "--start-offset", type=float, default=0.0, metavar="S", help="skip the first S seconds"
    )
    parser.add_argument(
        "--wait",
        type=float,
        default=1.0,
        metavar="S",
        help="longest wait for subscribers to match before the first message (default 1.0)",
    )
    parser.add_argument(
        "--clock",
        type=float,
        nargs="?",
        const=DEFAULT_CLOCK_HZ,
        default=0.0,
        metavar="HZ",
        help=f"publish /clock with bag time (default {DEFAULT_CLOCK_HZ:g} Hz when given)",
    )
    parser.add_argument(
        "--json", action="store_true", help="print a machine-readable summary line at the end"
    )
    driver = parser.add_argument_group(
        "with the fake driver",
        "re-simulate a recorded push in the MuJoCo world and compare (the bag's odometry "
        "(--odom-topic) and /object/ground_truth give the start state; the driver answers "
        "instead of them; cmd_vel may be Twist or TwistStamped)",
    )
    driver.add_argument(
        "--with-driver", action="store_true", help="replay one push with the fake driver"
    )
    driver.add_argument("--push", type=int, default=0, help="which push, from 0 (default 0)")
    driver.add_argument(
        "--object", help="object name or file (default: the bag's /object/description)"
    )
    driver.add_argument(
        "--friction", type=float, help="contact friction (default: the object's, else 0.25)"
    )
    driver.add_argument(
        "--link", choices=["front", "side", "side_right"], help="default: nearest in the shot"
    )
    driver.add_argument("--seed", type=int, default=0, help="seed of the world (default 0)")
    driver.add_argument(
        "--settle", type=float, default=1.0, metavar="S", help="simulated s after the push"
    )
    driver.add_argument(
        "--predictor-timeout",
        type=float,
        default=2.0,
        metavar="S",
        help="longest wait for /predict_push (0: do not ask; default 2)",
    )
    add_topic_arguments(driver)


def _warn(line: str) -> None:
    print(f"replay: warning: {line}", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    if args.with_driver:
        return _run_with_driver(args)
    import signal
    import threading

    from pioneer_push_predictor.bags import BagError
    from pioneer_push_predictor.ros.player import PlayOptions, replay_bag

    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    try:
        options = PlayOptions(
            rate=args.rate,
            loop=args.loop,
            topics=tuple(args.topics) if args.topics else None,
            start_offset_s=args.start_offset,
            discovery_wait_s=args.wait,
            clock_hz=args.clock,
        )
        result = replay_bag(
            args.bag, options, stop, _warn, lambda line: print(f"replay: {line}", flush=True)
        )
    except BagError as err:
        print(f"replay: {err}", file=sys.stderr)
        return 1
    stats = result.stats
    print(
        f"replay: published {stats.total} messages in {stats.wall_time_s:.2f} s "
        f"({stats.loops} pass{'es' if stats.loops != 1 else ''})"
    )
    if args.json:
        summary = {
            "published": stats.published,
            "loops": stats.loops,
            "wall_time_s": stats.wall_time_s,
            "skipped": result.skipped,
        }
        print(json.dumps(summary))
    # A bag missing messages its metadata.yaml declares (warned above) is not a clean replay.
    return 1 if result.missing_messages else 0


def _run_with_driver(args: argparse.Namespace) -> int:
    from pioneer_push_predictor.bags import BagError
    from pioneer_push_predictor.ros.replay_with_driver import (
        DriverReplayOptions,
        format_comparison,
        replay_bag_with_driver,
    )

    used = {"--loop": args.loop, "--topics": bool(args.topics),
            "--start-offset": args.start_offset != 0.0, "--clock": args.clock > 0}  # fmt: skip
    unsupported = [flag for flag, on in used.items() if on]
    if unsupported:
        print(f"replay: --with-driver does not take {', '.join(unsupported)}", file=sys.stderr)
        return 2
    try:
        options = DriverReplayOptions(
            push=args.push,
            rate=args.rate,
            object=args.object,
            friction=args.friction,
            link=args.link,
            seed=args.seed,
            settle_s=args.settle,
            predictor_timeout_s=args.predictor_timeout,
            topics=push_topics(args),
        )
        say = f"replay: re-simulating push {args.push} of {args.bag} with the fake driver"
        comparison = replay_bag_with_driver(
            args.bag, options, warn=_warn, say=lambda: print(say, flush=True)
        )
    except BagError as err:
        print(f"replay: {err}", file=sys.stderr)
        return 1
    print(format_comparison(comparison))
    if args.json:
        print(json.dumps(comparison.to_dict()))
    return 0
