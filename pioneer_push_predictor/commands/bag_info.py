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
import time
from typing import Any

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


def _when(ns: int) -> str:
    if not ns:
        return "—"
    stamp = time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(ns // 1_000_000_000))
    return f"{stamp}.{ns % 1_000_000_000 // 1_000_000:03d} UTC"


def run(args: argparse.Namespace) -> int:
    from pioneer_push_predictor.bags import BagError, BagReader, describe_qos, qos_to_dict

    try:
        with BagReader(args.bag, recover=args.recover, warn=_warn) as reader:
            info = reader.info
            read = reader.count_messages()
            problems = reader.type_problems()
    except BagError as err:
        print(f"{PROG}: {err}", file=sys.stderr)
        return 1
    topics: list[dict[str, Any]] = [
        {
            "name": t.name,
            "type": t.msgtype,
            "declared": t.declared,
            "read": read[t.name],
            "qos": [qos_to_dict(q) for q in t.offered_qos],
        }
        for t in info.topics
    ]
    if args.json:
        summary = {"storage": info.storage, "duration": info.duration_ns / 1e9, "topics": topics}
        print(json.dumps(summary))
    else:
        _print_table(info, topics, problems, describe_qos)
    off = [t for t in topics if t["declared"] is not None and t["declared"] != t["read"]]
    warned = any(t.declared is not None and t.declared != t.count for t in info.topics)
    if off and warned:  # the reader's warning above gave the counts
        return 1
    if off:
        declared = sum(t["declared"] for t in off)
        got = sum(t["read"] for t in off)
        names = ", ".join(t["name"] for t in off[:3]) + (", ..." if len(off) > 3 else "")
        print(
            f"{PROG}: {args.bag}: read {got} messages where metadata.yaml declares {declared} "
            f"({names})",
            file=sys.stderr,
        )
        return 1
    return 0


def _print_table(info, topics: list[dict], problems: dict[str, str], describe_qos) -> None:
    files = ", ".join(f.name for f in info.files)
    version = f", metadata.yaml version {info.metadata_version}" if info.metadata_version else ""
    if info.metadata_version is None:
        version = ", no metadata.yaml"
    total_read = sum(t["read"] for t in topics)
    declared = "—" if info.declared_count is None else str(info.declared_count)
    print(f"bag:       {info.path}")
    print(f"storage:   {info.storage} ({len(info.files)} file(s): {files}){version}")
    print(f"duration:  {info.duration_ns / 1e9:.3f} s, from {_when(info.start_ns)}")
    print(f"messages:  {total_read} read, {declared} declared")
    if not topics:
        print("topics:    none")
        return
    name_w = max(len("topic"), *(len(t["name"]) for t in topics))
    type_w = max(len("type"), *(len(t["type"]) for t in topics))
    print(f"{'topic':<{name_w}}  {'type':<{type_w}}  {'declared':>8}  {'read':>8}  offered QoS")
    for t, info_t in zip(topics, info.topics, strict=True):
        declared = "—" if t["declared"] is None else str(t["declared"])
        qos = describe_qos(info_t.offered_qos)
        print(
            f"{t['name']:<{name_w}}  {t['type']:<{type_w}}  {declared:>8}  {t['read']:>8}  {qos}"
        )
    for name, why in problems.items():
        print(f"cannot decode {name} here: {why}")
