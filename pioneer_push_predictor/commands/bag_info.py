"""``pioneer-push bag-info BAG``: what a bag holds, like ``ros2 bag info``, checked by reading.

Prints the storage, duration and per topic its type, the message count ``metadata.yaml``
declares and the count actually read (every raw message is read; no message type is
needed), and the QoS its publishers offered. Topics whose messages cannot be decoded here
are named with the reason. ``--json`` prints one object::

    {"storage": "mcap", "duration": 4.53,
     "topics": [{"name": "/topic", "type": "std_msgs/msg/String", "declared": 10,
                 "read": 10, "qos": [{"history": "keep_last", "depth": 10, ...}]}]}

(``declared`` is null without ``metadata.yaml``; QoS durations in seconds, null = infinite).
Exit code 0 when every declared count was read, 1 when counts differ or the bag cannot be
read (one line on stderr saying why).
"""

from __future__ import annotations

import argparse
import json
import sys

PROG = "bag-info"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.epilog = (
        "Declared: metadata.yaml's count (none without one); read: counted by reading every "
        'raw message. --json prints {"storage", "duration" (s), "topics": [{"name", '
        '"type", "declared", "read", "qos": [profiles]}]}. Exit code 1 when counts '
        "differ or the bag cannot be read. See docs/bags.md."
    )
    parser.add_argument(
        "bag", metavar="BAG", help="bag folder (with metadata.yaml), or one .mcap / .db3 file"
    )
    parser.add_argument("--json", action="store_true", help="print one JSON object instead")
    parser.add_argument(
        "--recover",
        action="store_true",
        help="read a truncated mcap file up to its last complete message",
    )


def _warn(line: str) -> None:
    print(f"{PROG}: warning: {line}", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    from pioneer_push_predictor.bags import BagError
    from pioneer_push_predictor.bags.summary import BagSummary

    try:
        summary = BagSummary.of(args.bag, recover=args.recover, warn=_warn)
    except BagError as err:
        print(f"{PROG}: {err}", file=sys.stderr)
        return 1
    print(json.dumps(summary.to_dict()) if args.json else summary.table())
    mismatch = summary.mismatch()
    if mismatch:
        print(f"{PROG}: {args.bag}: {mismatch}", file=sys.stderr)
    return 0 if mismatch is None else 1
