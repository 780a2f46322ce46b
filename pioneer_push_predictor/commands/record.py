"""``pioneer-push record``: record topics into a rosbag2 bag until Ctrl-C (SIGINT/SIGTERM).

``--pushes`` records what training and replay need from a pushing robot: the command topic
(``Twist`` or ``TwistStamped``), odometry, the depth camera's cloud, and — from the fake
driver or a motion-capture bridge — ``/object/ground_truth`` and ``/object/description``;
``--cmd-vel-topic``, ``--odom-topic`` and ``--cloud-topic`` rename them for a robot's driver.
"""

from __future__ import annotations

import argparse
import sys
import time

from pioneer_push_predictor.commands.push_topics import add_topic_arguments, push_topics

STORAGES = ("mcap", "sqlite3")
COMPRESSIONS = ("none", "zstd")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "-o",
        "--out",
        help="bag directory to create (refused if it exists); default rosbag2_<date>-<time>",
    )
    parser.add_argument(
        "--topics",
        nargs="+",
        metavar="TOPIC",
        help="topics to record (default: all, including ones that appear later)",
    )
    pushes = parser.add_argument_group(
        "pushes", "record the topics a push needs (training with train --bags, replay)"
    )
    pushes.add_argument(
        "--pushes",
        action="store_true",
        help="record the command, odometry and cloud topics below, /object/ground_truth and "
        "/object/description (plus any --topics)",
    )
    add_topic_arguments(pushes)
    parser.add_argument("--storage", choices=STORAGES, default="mcap", help="default: mcap")
    parser.add_argument(
        "--compression",
        choices=COMPRESSIONS,
        default="none",
        help="zstd: mcap chunks (mcap) or each message (sqlite3); default: none",
    )
    parser.add_argument(
        "--discovery-period",
        type=float,
        default=0.2,
        metavar="S",
        help="seconds between scans for new topics (default 0.2)",
    )


def run(args: argparse.Namespace) -> int:
    import signal
    import threading

    from pioneer_push_predictor.bags import BagError, BagWriter, Compression, Storage
    from pioneer_push_predictor.ros.bag_bridge import find_msg_definition
    from pioneer_push_predictor.ros.recorder import record_until

    out = args.out or time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S")
    topics = list(args.topics or [])
    if args.pushes:
        t = push_topics(args)
        topics = list(dict.fromkeys([t.cmd_vel, t.odom, t.cloud, t.ground_truth, t.description,
                                     *topics]))  # fmt: skip
    if not args.discovery_period > 0:
        print(
            f"record: --discovery-period must be > 0, got {args.discovery_period}", file=sys.stderr
        )
        return 2
    try:
        writer = BagWriter(
            out, Storage(args.storage), Compression(args.compression), lookup=find_msg_definition
        )
    except BagError as err:
        print(f"record: {err}", file=sys.stderr)
        return 1
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    what = ", ".join(topics) if topics else "all topics"
    counts = record_until(
        writer, topics or None, stop, args.discovery_period,
        started=lambda: print(f"record: recording {what} into {out} ({args.storage}); "
                              "Ctrl-C to stop", flush=True),
    )  # fmt: skip
    print(f"record: wrote {sum(counts.values())} messages on {len(counts)} topics to {out}")
    for topic, count in sorted(counts.items()):
        print(f"  {topic}: {count}")
    if args.pushes:
        t = push_topics(args)
        for topic, option in ((t.cmd_vel, "--cmd-vel-topic"), (t.odom, "--odom-topic"),
                              (t.cloud, "--cloud-topic")):  # fmt: skip
            if not counts.get(topic):
                print(
                    f"record: note: nothing on {topic} (another name? {option})", file=sys.stderr
                )
    return 0
