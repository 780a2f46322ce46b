"""``metadata.yaml`` of a rosbag2 bag (versions 1–9), checked field by field.

rosbag2 writes the file when a recording ends (and at each split): the storage plugin, the
storage files, the recording's start and duration, and per topic its type, serialization
format, offered QoS profiles (a YAML string up to version 8, a list from version 9) and how
many messages it *declares*. The storage files are the truth about messages; the file is
the bag's own account of them, which :class:`~pioneer_push_predictor.bags.BagReader`
compares against what it reads.

A file that cannot be used raises :class:`~pioneer_push_predictor.bags.BagError` with one
line naming the file and the field (``…/metadata.yaml: field 'version' must be an integer,
got 'nine'``); a topic whose QoS profiles do not parse keeps none, with a warning.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path, PurePath
from typing import Any

import yaml
from rosbags.interfaces import Qos
from rosbags.rosbag2.metadata import parse_qos

from pioneer_push_predictor.bags.errors import BagError

METADATA_FILE = "metadata.yaml"
_ROOT = "rosbag2_bagfile_information"
#: The newest metadata version whose layout this module knows (Jazzy writes 9).
KNOWN_VERSION = 9
#: Storage plugins whose files can be read: ``storage_identifier`` → file suffix.
STORAGE_SUFFIXES = {"mcap": ".mcap", "sqlite3": ".db3"}
COMPRESSION_MODES = ("", "file", "message")


@dataclass(frozen=True)
class TopicMetadata:
    """One entry of ``topics_with_message_count``."""

    name: str
    msgtype: str
    serialization_format: str
    offered_qos: tuple[Qos, ...]
    type_hash: str
    declared: int


@dataclass(frozen=True)
class BagMetadata:
    """The checked content of a ``metadata.yaml`` (times in ns since the epoch)."""

    path: Path
    version: int
    storage: str
    files: tuple[str, ...]
    compression_format: str
    compression_mode: str
    start_ns: int
    duration_ns: int
    message_count: int
    topics: tuple[TopicMetadata, ...]
    warnings: tuple[str, ...] = ()


class _Fields:
    """Typed access to one mapping of the file, naming the field in every error."""

    def __init__(self, path: Path, mapping: Mapping, where: str = "") -> None:
        self.path = path
        self.mapping = mapping
        self.where = where

    def _name(self, key: str) -> str:
        return f"{self.where}.{key}" if self.where else key

    def fail(self, key: str, text: str) -> BagError:
        return BagError(f"{self.path}: field '{self._name(key)}' {text}")

    def get(self, key: str, kind: type | tuple[type, ...], default: object = ...) -> Any:
        if key not in self.mapping or self.mapping[key] is None:
            if default is ...:
                raise self.fail(key, "is missing")
            return default
        value = self.mapping[key]
        if isinstance(value, bool) or not isinstance(value, kind):
            names = {int: "an integer", str: "a string", list: "a list", dict: "a mapping"}
            kinds = kind if isinstance(kind, tuple) else (kind,)
            wanted = " or ".join(names.get(k, k.__name__) for k in kinds)
            raise self.fail(key, f"must be {wanted}, got {value!r}"[:200])
        return value

    def integer(self, key: str, default: object = ..., minimum: int | None = None) -> int:
        value: int = self.get(key, int, default)
        if minimum is not None and value < minimum:
            raise self.fail(key, f"must be >= {minimum}, got {value}")
        return value

    def sub(self, key: str, default: object = ...) -> _Fields:
        value = self.get(key, dict, default)
        return _Fields(self.path, value if isinstance(value, dict) else {}, self._name(key))


def read_metadata(path: Path | str, name: str | None = None) -> BagMetadata:
    """Parse and check ``metadata.yaml`` at ``path`` (the file, or its bag folder); errors
    and warnings call the file ``name`` (default: its path).

    Raises:
        BagError: the file is missing, empty, not YAML, or a field is missing or wrong.
    """
    path = Path(path)
    if path.is_dir():
        path = path / METADATA_FILE
    label = Path(name) if name is not None else path
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        msg = f"cannot read {label}: {err}"
        raise BagError(msg) from err
    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        problem = getattr(err, "problem", None) or type(err).__name__
        msg = f"{label} is not valid YAML{where}: {problem}"
        raise BagError(msg) from err
    if document is None:
        msg = f"{label} is empty (a rosbag2 metadata.yaml starts with '{_ROOT}:')"
        raise BagError(msg)
    if not isinstance(document, dict) or not isinstance(document.get(_ROOT), dict):
        msg = f"{label}: no '{_ROOT}' mapping at the top (not a rosbag2 metadata.yaml)"
        raise BagError(msg)
    return replace(_parse(label, _Fields(label, document[_ROOT])), path=path)


def _parse(path: Path, info: _Fields) -> BagMetadata:
    warnings: list[str] = []
    version = info.integer("version", minimum=1)
    if version > KNOWN_VERSION:
        warnings.append(
            f"{path}: version {version} is newer than the versions known here "
            f"(1-{KNOWN_VERSION}); reading it as version {KNOWN_VERSION}"
        )
    storage = info.get("storage_identifier", str)
    if storage not in STORAGE_SUFFIXES:
        known = ", ".join(STORAGE_SUFFIXES)
        raise info.fail("storage_identifier", f"is {storage!r}: only {known} can be read")
    files = info.get("relative_file_paths", list)
    for k, name in enumerate(files):
        if not isinstance(name, str) or not name:
            raise info.fail(f"relative_file_paths[{k}]", f"must be a file name, got {name!r}")
    compression_format = info.get("compression_format", str, "")
    compression_mode = info.get("compression_mode", str, "").lower()
    compression_mode = "" if compression_mode == "none" else compression_mode
    if compression_mode not in COMPRESSION_MODES:
        raise info.fail("compression_mode", f"is {compression_mode!r}: not none, file or message")
    if compression_mode and compression_format != "zstd":
        raise info.fail(
            "compression_format", f"is {compression_format!r}: only zstd compression is read"
        )
    start = info.sub("starting_time").integer("nanoseconds_since_epoch")
    duration = info.sub("duration").integer("nanoseconds", minimum=0)
    count = info.integer("message_count", minimum=0)
    entries = info.get("topics_with_message_count", list, [])
    topics = []
    for k, entry in enumerate(entries):
        where = f"topics_with_message_count[{k}]"
        if not isinstance(entry, dict):
            raise info.fail(where, f"must be a mapping, got {entry!r}"[:200])
        topic = _topic(path, _Fields(path, entry, where), warnings)
        topics.append(topic)
    return BagMetadata(
        path=path,
        version=version,
        storage=storage,
        files=tuple(PurePath(name).name for name in files),
        compression_format=compression_format,
        compression_mode=compression_mode,
        start_ns=start,
        duration_ns=duration,
        message_count=count,
        topics=tuple(topics),
        warnings=tuple(warnings),
    )


def _topic(path: Path, entry: _Fields, warnings: list[str]) -> TopicMetadata:
    meta = entry.sub("topic_metadata")
    name = meta.get("name", str)
    qos_field = meta.get("offered_qos_profiles", (str, list), "")
    try:
        qos = tuple(parse_qos(qos_field))
    # rosbags raises ReaderError for bad YAML, KeyError/TypeError for incomplete profiles.
    except Exception as err:
        text = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        warnings.append(
            f"{path}: topic {name}: field '{meta.where}.offered_qos_profiles' does not parse "
            f"({text}); using no offered QoS"
        )
        qos = ()
    return TopicMetadata(
        name=name,
        msgtype=meta.get("type", str),
        serialization_format=meta.get("serialization_format", str, "cdr"),
        offered_qos=qos,
        type_hash=meta.get("type_description_hash", str, ""),
        declared=entry.integer("message_count", minimum=0),
    )
