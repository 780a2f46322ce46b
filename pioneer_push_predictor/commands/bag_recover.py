"""``pioneer-push bag-recover BAG OUT``: rewrite what a damaged bag holds into a new bag.

For a recording that never finished (killed, power lost): its truncated mcap file has no
index and no footer, and often there is no ``metadata.yaml``. Every complete message is
read (:mod:`pioneer_push_predictor.bags.recover`) and written, bytes unchanged, with each
topic's type, definition and QoS, into a new complete bag ``OUT`` (refused if it exists).
Exit code 0 when messages were recovered, 1 when none could be (or the bag is unreadable).
"""

from __future__ import annotations

import argparse
import json
import sys

PROG = "bag-recover"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.epilog = (
        "For a recording that never finished: its mcap file has no index and footer. Every "
        "complete message is written, bytes unchanged, with its topic's type, definition and "
        "QoS, into the new bag OUT. Exit code 1 when nothing could be recovered."
    )
    parser.add_argument("bag", metavar="BAG", help="damaged bag: folder, or one .mcap / .db3 file")
    parser.add_argument("out", metavar="OUT", help="new bag folder to write (must not exist)")
    parser.add_argument("--storage", choices=("mcap", "sqlite3"), default="mcap")
    parser.add_argument(
        "--compression", choices=("none", "zstd"), default="none", help="default: none"
    )
    parser.add_argument(
        "--json", action="store_true", help="print a machine-readable summary line at the end"
    )


def run(args: argparse.Namespace) -> int:
    from pioneer_push_predictor.bags import BagError, Compression, Storage, recover_bag

    def warn(line: str) -> None:
        print(f"{PROG}: {line}", file=sys.stderr)

    try:
        result = recover_bag(
            args.bag, args.out, Storage(args.storage), Compression(args.compression), warn
        )
    except BagError as err:
        print(f"{PROG}: {err}", file=sys.stderr)
        return 1
    for topic, why in result.skipped.items():
        print(f"{PROG}: not written: {topic}: {why}", file=sys.stderr)
    print(f"{PROG}: wrote {result.total} messages on {len(result.written)} topics to {args.out}")
    for topic, count in result.written.items():
        print(f"  {topic}: {count}")
    if args.json:
        summary = {
            "out": str(result.path),
            "written": result.written,
            "skipped": result.skipped,
            "recoveries": list(result.recoveries),
        }
        print(json.dumps(summary))
    return 0 if result.total else 1
