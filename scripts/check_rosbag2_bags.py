"""Read every bag under a folder with BagReader and check the counts against independent
readers; print a Markdown table (the one in docs/bags.md).

The bags are the real rosbag2 tool's test bags (not shipped here)::

    git clone --depth 1 https://github.com/ros2/rosbag2 /tmp/rosbag2
    python scripts/check_rosbag2_bags.py /tmp/rosbag2

Per bag (every folder with a ``metadata.yaml``): the count ``metadata.yaml`` declares, the
count rosbags' own folder reader yields (``rosbags.rosbag2.Reader``), the count BagReader
reads (raw messages, no types needed), the count of an independent reader (the ``mcap``
library for ``.mcap`` files, Python's ``sqlite3`` for ``.db3``), how many BagReader decodes,
and for the topics it cannot decode the one-line reason. Exit code 1 when any count read
differs from the independent one.
"""

from __future__ import annotations

import argparse
import sqlite3
import sys
from collections import Counter
from pathlib import Path

from mcap.reader import make_reader
from rosbags.rosbag2 import Reader as RosbagsReader

from pioneer_push_predictor.bags import BagError, BagReader


def independent_counts(bag: Path) -> Counter:
    """``{topic: messages}`` by the mcap library and sqlite3 (not rosbags)."""
    counts: Counter = Counter()
    for f in sorted(bag.iterdir()):
        if f.suffix == ".mcap":
            with f.open("rb") as stream:
                for _schema, channel, _message in make_reader(stream).iter_messages():
                    counts[channel.topic] += 1
        elif f.suffix == ".db3":
            db = sqlite3.connect(f"file:{f}?immutable=1", uri=True)
            for name, n in db.execute(
                "SELECT topics.name, count(messages.id) FROM topics "
                "JOIN messages ON messages.topic_id = topics.id GROUP BY topics.id"
            ):
                counts[name] += n
            db.close()
    return counts


def rosbags_count(bag: Path) -> str:
    try:
        with RosbagsReader(bag) as reader:
            return str(sum(1 for _ in reader.messages()))
    except Exception as err:  # report, do not stop: this column shows rosbags' own limits
        return f"error: {str(err).splitlines()[0][:60]}"


def check(bag: Path) -> dict:
    row = {"bag": bag, "rosbags": rosbags_count(bag), "independent": independent_counts(bag)}
    try:
        with BagReader(bag, warn=lambda _line: None) as reader:
            row["storage"] = reader.info.storage
            row["version"] = reader.info.metadata_version
            row["declared"] = reader.info.declared_count
            row["read"] = Counter({k: v for k, v in reader.count_messages().items() if v})
            problems = reader.type_problems()
            row["decoded"] = 0
            for message in reader.messages():
                if message.topic not in problems:
                    reader.decode(message)
                    row["decoded"] += 1
            row["problems"] = problems
    except BagError as err:
        row["error"] = str(err)
    return row


def _reasons(problems: dict[str, str]) -> str:
    """The topics that cannot be decoded, grouped by reason."""
    by_reason: dict[str, list[str]] = {}
    for topic, why in problems.items():
        by_reason.setdefault(why, []).append(topic)
    return "; ".join(f"{', '.join(ts)}: {why}" for why, ts in by_reason.items())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", type=Path, help="folder searched for bags (metadata.yaml)")
    args = parser.parse_args(argv)
    bags = sorted(p.parent for p in args.root.rglob("metadata.yaml"))
    if not bags:
        print(f"no bag (metadata.yaml) under {args.root}", file=sys.stderr)
        return 1
    print("| bag | storage | v | declared | rosbags folder reader | read | independent "
          "| decoded | not decoded (one line each) |")  # fmt: skip
    print("|---|---|---|---:|---:|---:|---:|---:|---|")
    equal = 0
    for bag in bags:
        row = check(bag)
        name = bag.relative_to(args.root)
        independent = sum(row["independent"].values())
        if "error" in row:
            cells = f"| {row['rosbags']} | error | {independent} | | {row['error']} |"
            print(f"| `{name}` | | | {cells}")
            continue
        same = row["read"] == row["independent"]
        equal += same
        read = f"{sum(row['read'].values())}" + ("" if same else " (differs)")
        print(
            f"| `{name}` | {row['storage']} | {row['version']} | {row['declared']} "
            f"| {row['rosbags']} | {read} | {independent} | {row['decoded']} "
            f"| {_reasons(row['problems'])} |"
        )
    print(f"\n{equal} of {len(bags)} bags: every topic's count read equals the independent one.")
    return 0 if equal == len(bags) else 1


if __name__ == "__main__":
    sys.exit(main())
