"""``pioneer-push replay BAG``: publish a rosbag2 bag's messages with their original timing."""

from __future__ import annotations

import argparse
import json
import sys

#: ``--clock`` without a value publishes /clock at this rate (as ``ros2 bag play``).
DEFAULT_CLOCK_HZ = 40.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", metavar="BAG", help="rosbag2 bag directory (mcap or sqlite3)")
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


def run(args: argparse.Namespace) -> int:
    import signal
    import threading

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from pioneer_push_predictor.bags import BagError, BagReader
    from pioneer_push_predictor.ros.bag_bridge import message_class
    from pioneer_push_predictor.ros.player import PlayOptions, play

    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    context = rclpy.Context()
    try:
        options = PlayOptions(
            rate=args.rate,
            loop=args.loop,
            topics=tuple(args.topics) if args.topics else None,
            start_offset_s=args.start_offset,
            discovery_wait_s=args.wait,
            clock_hz=args.clock,
        )
        with BagReader(args.bag) as reader:
            info = reader.info
            selected = options.topics or info.topic_names
            for name in selected:  # fail before any DDS traffic
                message_class(info.topic(name).msgtype)
            print(
                f"replay: {args.bag}: {info.message_count} messages on {len(info.topics)} "
                f"topics, {info.duration_ns / 1e9:.2f} s, at rate {options.rate:g}",
                flush=True,
            )
            rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
            node = rclpy.create_node("bag_player", context=context)
            try:
                stats = play(node, reader, options, stop)
            finally:
                node.destroy_node()
    except BagError as err:
        print(f"replay: {err}", file=sys.stderr)
        return 1
    finally:
        rclpy.try_shutdown(context=context)
    print(
        f"replay: published {stats.total} messages in {stats.wall_time_s:.2f} s "
        f"({stats.loops} pass{'es' if stats.loops != 1 else ''})"
    )
    if args.json:
        summary = {
            "published": stats.published,
            "loops": stats.loops,
            "wall_time_s": stats.wall_time_s,
        }
        print(json.dumps(summary))
    return 0
