"""Bags as ``ros2 bag`` writes them, made by the tests themselves (no copied bag files).

Each helper reproduces one thing real rosbag2 bags do and our own writer never does:

- :func:`patch_metadata_qos`: ``metadata.yaml`` records other QoS profiles than the storage
  file (rosbag2 ≤ Humble wrote version 4–8 metadata with ``offered_qos_profiles`` as a YAML
  *string* and infinity as ``{sec: 2147483647, nsec: 4294967295}``, the storage ``0``; or
  an empty list on one side);
- :func:`write_old_sqlite3`: a ``.db3`` written with ``sqlite3`` directly in the schema of
  rosbag2 before Iron (no ``message_definitions`` table: types must be known to the reader);
- :func:`write_mcap`: an ``.mcap`` written with the ``mcap`` library directly, as rosbag2's
  mcap plugin does (``ros2`` profile, ``ros2msg`` schemas, QoS in channel metadata), with
  whatever schema text a test wants — e.g. a service's whole ``.srv`` text for its
  ``_Event`` type, as rosbag2 stores service events;
- :func:`write_metadata`: a hand-made ``metadata.yaml`` of any version;
- :func:`independent_counts`: per-topic message counts by the ``mcap`` library or
  ``sqlite3``, the oracle the bag reader is checked against.
"""

from __future__ import annotations

import sqlite3
from collections import Counter
from pathlib import Path

import yaml
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

#: rosbag2's legacy (≤ v8) spelling of an infinite duration, and its zero.
LEGACY_INFINITE = {"sec": 2147483647, "nsec": 4294967295}
ZERO = {"sec": 0, "nsec": 0}


def qos_dict(deadline: dict = ZERO, reliability: int = 1, durability: int = 2) -> dict:
    """One offered profile as rosbag2 ≤ v8 writes it (enums as numbers)."""
    return {
        "history": 3,
        "depth": 0,
        "reliability": reliability,
        "durability": durability,
        "deadline": dict(deadline),
        "lifespan": dict(ZERO),
        "liveliness": 1,
        "liveliness_lease_duration": dict(ZERO),
        "avoid_ros_namespace_conventions": False,
    }


def qos_string(profiles: list[dict]) -> str:
    """``offered_qos_profiles`` as the YAML string of metadata versions 4–8 ("" for none)."""
    return yaml.safe_dump(profiles, sort_keys=False).strip() if profiles else ""


def patch_metadata_qos(bag: Path, profiles: dict[str, list[dict]], version: int = 8) -> None:
    """Rewrite ``bag``'s ``metadata.yaml`` as version ``version`` with the given offered
    profiles per topic (as a v4–v8 string), leaving the storage file as it is."""
    path = bag / "metadata.yaml"
    doc = yaml.safe_load(path.read_text())
    info = doc["rosbag2_bagfile_information"]
    info["version"] = version
    for entry in info["topics_with_message_count"]:
        name = entry["topic_metadata"]["name"]
        if name in profiles:
            entry["topic_metadata"]["offered_qos_profiles"] = qos_string(profiles[name])
    path.write_text(yaml.safe_dump(doc, sort_keys=False))


def write_metadata(
    bag: Path,
    storage: str,
    files: list[str],
    topics: list[tuple[str, str, int, str]],
    start_ns: int,
    duration_ns: int,
    version: int = 4,
) -> Path:
    """A ``metadata.yaml`` with ``topics`` = ``(name, type, declared count, QoS string)``."""
    doc = {
        "rosbag2_bagfile_information": {
            "version": version,
            "storage_identifier": storage,
            "relative_file_paths": files,
            "duration": {"nanoseconds": duration_ns},
            "starting_time": {"nanoseconds_since_epoch": start_ns},
            "message_count": sum(t[2] for t in topics),
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": name,
                        "type": msgtype,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": qos,
                    },
                    "message_count": count,
                }
                for name, msgtype, count, qos in topics
            ],
            "compression_format": "",
            "compression_mode": "",
        }
    }
    path = bag / "metadata.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def write_old_sqlite3(path: Path, topics: list[tuple[str, str, str]], messages) -> Path:
    """A ``.db3`` in the pre-Iron schema (no definitions): ``topics`` = ``(name, type, QoS
    string)``, ``messages`` = ``(topic index, timestamp ns, CDR bytes)``."""
    db = sqlite3.connect(path)
    db.executescript(
        """
        CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL,
                            serialization_format TEXT NOT NULL,
                            offered_qos_profiles TEXT NOT NULL);
        CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL,
                              timestamp INTEGER NOT NULL, data BLOB NOT NULL);
        CREATE INDEX timestamp_idx ON messages (timestamp ASC);
        """
    )
    for k, (name, msgtype, qos) in enumerate(topics, start=1):
        db.execute("INSERT INTO topics VALUES (?, ?, ?, 'cdr', ?)", (k, name, msgtype, qos))
    for index, ns, data in messages:
        db.execute(
            "INSERT INTO messages(topic_id, timestamp, data) VALUES (?, ?, ?)",
            (index + 1, ns, data),
        )
    db.commit()
    db.close()
    return path


def write_mcap(
    path: Path,
    channels: list[tuple[str, str, str, str]],
    messages,
    compression: CompressionType = CompressionType.ZSTD,
    chunk_size: int = 1024 * 1024,
) -> Path:
    """An ``.mcap`` as rosbag2's plugin writes it: ``channels`` = ``(topic, type, schema
    text, QoS string)``, ``messages`` = ``(channel index, log time ns, CDR bytes)``."""
    with path.open("wb") as f:
        writer = Writer(f, compression=compression, chunk_size=chunk_size)
        writer.start(profile="ros2", library="rosbag2-like test writer")
        schemas: dict[str, int] = {}
        ids = []
        for topic, msgtype, text, qos in channels:
            if msgtype not in schemas:
                schemas[msgtype] = writer.register_schema(msgtype, "ros2msg", text.encode())
            ids.append(
                writer.register_channel(
                    topic, "cdr", schemas[msgtype], {"offered_qos_profiles": qos}
                )
            )
        for index, ns, data in messages:
            writer.add_message(ids[index], ns, data, ns)
        writer.finish()
    return path


def independent_counts(bag: Path) -> Counter:
    """``{topic: messages}`` of every storage file of ``bag`` (a folder or one file), read
    with the ``mcap`` library or ``sqlite3`` — not with rosbags."""
    files = [bag] if bag.is_file() else sorted(bag.iterdir())
    counts: Counter = Counter()
    for f in files:
        if f.suffix == ".mcap":
            with f.open("rb") as stream:
                for _schema, channel, _message in make_reader(stream).iter_messages():
                    counts[channel.topic] += 1
        elif f.suffix == ".db3":
            db = sqlite3.connect(f"file:{f}?immutable=1", uri=True)
            rows = db.execute(
                "SELECT topics.name, count(messages.id) FROM topics "
                "JOIN messages ON messages.topic_id = topics.id GROUP BY topics.id"
            )
            for name, n in rows:
                counts[name] += n
            db.close()
    return counts
