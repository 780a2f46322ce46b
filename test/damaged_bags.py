"""The damaged-bag catalogue: each maker writes a small good bag (100 ``/numbers``, 10
``/words``) into ``tmp_path`` and damages it one way; ``EXPECTED`` is what the one line of
the error must say. Used by the bag-info tests (pure) and the replay tests (DDS)."""

from __future__ import annotations

from pathlib import Path

import yaml

from pioneer_push_predictor.bags import BagWriter, Storage, make_typestore

UINT32 = "std_msgs/msg/UInt32"
STRING = "std_msgs/msg/String"
T0 = 1_700_000_000_000_000_000
MS = 1_000_000


def good_bag(path: Path, n: int = 100, storage: Storage = Storage.MCAP) -> Path:
    store = make_typestore()
    with BagWriter(path, storage, typestore=store) as writer:
        writer.add_topic("/numbers", UINT32)
        writer.add_topic("/words", STRING)
        for i in range(n):
            data = store.serialize_cdr(store.types[UINT32](data=i), UINT32)
            writer.write("/numbers", T0 + i * MS, data)
            if i % 10 == 0:
                word = store.serialize_cdr(store.types[STRING](data=f"w{i}"), STRING)
                writer.write("/words", T0 + i * MS, word)
    return path


def _storage(bag: Path) -> Path:
    (file,) = [p for p in bag.iterdir() if p.suffix in (".mcap", ".db3")]
    return file


def _edit_metadata(bag: Path, edit) -> Path:
    path = bag / "metadata.yaml"
    doc = yaml.safe_load(path.read_text())
    edit(doc["rosbag2_bagfile_information"])
    path.write_text(yaml.safe_dump(doc))
    return bag


def truncated_mcap(tmp_path: Path) -> Path:
    bag = good_bag(tmp_path / "truncated", 3000)
    file = _storage(bag)
    file.write_bytes(file.read_bytes()[: file.stat().st_size * 2 // 3])
    return bag


def truncated_mcap_no_metadata(tmp_path: Path) -> Path:
    bag = truncated_mcap(tmp_path)
    (bag / "metadata.yaml").unlink()
    return bag


def version_nine(tmp_path: Path) -> Path:
    return _edit_metadata(good_bag(tmp_path / "nine"), lambda info: info.update(version="nine"))


def empty_metadata(tmp_path: Path) -> Path:
    bag = good_bag(tmp_path / "empty_metadata")
    (bag / "metadata.yaml").write_text("")
    return bag


def not_yaml(tmp_path: Path) -> Path:
    bag = good_bag(tmp_path / "not_yaml")
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: [9\n")
    return bag


def declared_700_read_7(tmp_path: Path) -> Path:
    bag = good_bag(tmp_path / "short", 7)

    def edit(info: dict) -> None:
        info["message_count"] = 701
        info["topics_with_message_count"][0]["message_count"] = 700

    return _edit_metadata(bag, edit)


def missing_storage(tmp_path: Path) -> Path:
    bag = good_bag(tmp_path / "missing")
    _storage(bag).unlink()
    return bag


def garbage_db3(tmp_path: Path) -> Path:
    bag = good_bag(tmp_path / "garbage", storage=Storage.SQLITE3)
    _storage(bag).write_bytes(bytes(range(256)) * 64)
    return bag


#: ``(maker, what the one line says)``.
CATALOGUE = {
    "truncated-mcap": (truncated_mcap, "is truncated (no mcap footer"),
    "truncated-mcap-no-metadata": (truncated_mcap_no_metadata, "is truncated (no mcap footer"),
    "version-nine": (version_nine, "field 'version' must be an integer, got 'nine'"),
    "empty-metadata": (empty_metadata, "metadata.yaml is empty"),
    "not-yaml": (not_yaml, "metadata.yaml is not valid YAML"),
    "declared-700-read-7": (declared_700_read_7, "declares 701 messages, the storage files hold"),
    "missing-storage": (missing_storage, "storage file(s) missing: missing.mcap"),
    "garbage-db3": (garbage_db3, "garbage.db3"),
}
