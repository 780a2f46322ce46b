"""Reading rosbag2 bags (mcap or sqlite3, any compression) into small typed records.

A bag is a folder with ``metadata.yaml`` and its storage files, a folder with storage files
only (a recording that never finished), or one ``.mcap`` / ``.db3`` file — whatever
``ros2 bag`` and ``rosbags`` accept. The storage files are read one by one through rosbags'
own per-file readers and merged in time order; ``metadata.yaml`` is read for what it
declares (counts, QoS, serialization) and checked against them:

- every message in the storage files is read, whatever QoS profiles the files and
  ``metadata.yaml`` record for it (rosbags' folder reader keeps only messages whose
  connection's QoS in the file equals the one in ``metadata.yaml``, and ``ros2 bag`` writes
  them differently: a deadline of ``0`` vs. ``2147483647`` s, or an empty list);
- when the storage holds another count than ``metadata.yaml`` declares, the reader says so
  (a warning with both counts), never silently;
- types are handled per topic: a topic whose type is neither a standard Jazzy type nor
  defined by the bag, whose stored definition does not parse, or whose serialization is not
  CDR, cannot be decoded (:meth:`BagReader.type_problems` says why, in one line); every
  other topic decodes. Reading raw messages needs no type at all.

Every damage — no bag, a bad ``metadata.yaml``, a truncated mcap file, a corrupt storage —
surfaces as one :class:`BagError` with a readable message, when the bag is opened or while
its messages are read. A truncated mcap file is read with ``recover=True``
(:mod:`pioneer_push_predictor.bags.recover`: every complete message).
"""

from __future__ import annotations

import heapq
import logging
import shutil
import sys
import tempfile
from collections.abc import Callable, Collection, Iterable, Iterator
from pathlib import Path
from types import TracebackType
from typing import Any, NamedTuple

from rosbags.interfaces import Connection, MessageDefinitionFormat, Qos
from rosbags.rosbag2.storage_mcap import McapReader
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Reader
from rosbags.typesys import get_types_from_idl, get_types_from_msg
from rosbags.typesys.store import Typestore

if sys.version_info >= (3, 14):  # pragma: no cover - rosbags' own choice of zstd module
    from compression import zstd
else:
    from backports import zstd

from pioneer_push_predictor.bags.errors import BagError
from pioneer_push_predictor.bags.metadata import METADATA_FILE, BagMetadata, read_metadata
from pioneer_push_predictor.bags.recover import MAGIC, RecoveringMcapReader, Recovery
from pioneer_push_predictor.bags.types import make_typestore, referenced_types, service_types

#: Storage file suffixes read, and their storage plugin names.
STORAGE_SUFFIXES = {".mcap": "mcap", ".db3": "sqlite3"}
_PLUGIN_SUFFIX = {plugin: suffix for suffix, plugin in STORAGE_SUFFIXES.items()}
_ZSTD_SUFFIX = ".zstd"
#: Topics named in a count-mismatch warning before "...".
_WARN_TOPICS = 3
CDR = "cdr"

logger = logging.getLogger(__name__)

#: ``warn(line)``: where the reader's warnings go (default: this module's logger).
Warn = Callable[[str], None]
#: One storage file's reader: rosbags' own, or the recovering one for a cut mcap file.
Storage = McapReader | Sqlite3Reader | RecoveringMcapReader


class TopicInfo(NamedTuple):
    """One recorded topic: its type, the messages its storage files hold (``count``), the QoS
    its publishers offered, the count ``metadata.yaml`` declares (None without one) and its
    serialization format."""

    name: str
    msgtype: str
    count: int  # type: ignore[assignment]  # the field hides tuple.count, as intended
    offered_qos: tuple[Qos, ...]
    declared: int | None = None
    serialization_format: str = CDR


class BagInfo(NamedTuple):
    """A bag's summary. Times in nanoseconds since the epoch (recording clock): the first and
    the last message's; ``declared_count`` is ``metadata.yaml``'s (None without one);
    ``warnings`` what did not add up, one line each."""

    path: Path
    storage: str
    start_ns: int
    end_ns: int
    message_count: int
    topics: tuple[TopicInfo, ...]
    files: tuple[Path, ...] = ()
    declared_count: int | None = None
    warnings: tuple[str, ...] = ()
    metadata_version: int | None = None

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_ns - self.start_ns)

    @property
    def missing_messages(self) -> int:
        """Messages ``metadata.yaml`` declares that the storage files do not hold (0 when
        nothing is missing or there is no ``metadata.yaml``)."""
        if self.declared_count is None:
            return 0
        per_topic = sum(max(0, (t.declared or 0) - t.count) for t in self.topics)
        return max(per_topic, self.declared_count - self.message_count)

    def topic(self, name: str) -> TopicInfo:
        for info in self.topics:
            if info.name == name:
                return info
        msg = f"bag {self.path} has no topic {name} (it has {', '.join(self.topic_names)})"
        raise BagError(msg)

    @property
    def topic_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.topics)


class BagMessage(NamedTuple):
    """One recorded message: receive time (ns since epoch), topic, type and CDR bytes."""

    timestamp_ns: int
    topic: str
    msgtype: str
    data: bytes


def normal_type(msgtype: str) -> str:
    """``pkg/msg/Name`` for the old two-part spelling ``pkg/Name`` (rosbag2 before Foxy)."""
    parts = msgtype.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 and all(parts) else msgtype


def _first_line(err: BaseException) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__


def storage_files(folder: Path) -> list[Path]:
    """The storage files (``.mcap``, ``.db3``, also zstd-compressed) directly in ``folder``."""
    return sorted(
        p
        for p in folder.iterdir()
        if p.is_file() and _suffix(p) in STORAGE_SUFFIXES and not p.name.startswith(".")
    )


def _suffix(path: Path) -> str:
    return Path(path.stem).suffix if path.suffix == _ZSTD_SUFFIX else path.suffix


def is_bag(path: Path | str) -> bool:
    """Whether ``path`` is something :class:`BagReader` opens (a folder with
    ``metadata.yaml`` or storage files, or one storage file)."""
    path = Path(path)
    if path.is_file():
        return _suffix(path) in STORAGE_SUFFIXES or path.name == METADATA_FILE
    return path.is_dir() and ((path / METADATA_FILE).is_file() or bool(storage_files(path)))


def find_bags(paths: Iterable[Path | str]) -> list[Path]:
    """Every bag named: a folder with ``metadata.yaml`` or one storage file is a bag; another
    folder holds bags — its storage files, and its subfolders that :func:`is_bag` (sorted).
    (:class:`BagReader` reads a folder of storage files without ``metadata.yaml`` as one bag;
    here each of its files is one.)

    Raises:
        BagError: a path does not exist, or a folder holds no bag.
    """
    bags: list[Path] = []
    for p in map(Path, paths):
        if p.is_file() and _suffix(p) in STORAGE_SUFFIXES:
            bags.append(p)
        elif (p / METADATA_FILE).is_file():
            bags.append(p)
        elif p.is_dir():
            inner = sorted(
                d
                for d in p.iterdir()
                if (d.is_file() and _suffix(d) in STORAGE_SUFFIXES) or (d.is_dir() and is_bag(d))
            )
            if not inner:
                msg = (
                    f"{p} is neither a bag (no metadata.yaml, .mcap or .db3 in it) nor a "
                    "folder of bags"
                )
                raise BagError(msg)
            bags.extend(inner)
        elif p.exists():
            msg = f"{p} is not a bag: give a bag folder, a .mcap or a .db3 file"
            raise BagError(msg)
        else:
            msg = f"bag {p} does not exist"
            raise BagError(msg)
    return bags


class _Topic:
    """What the reader gathers about one topic while opening."""

    def __init__(self, name: str, msgtype: str) -> None:
        self.name = name
        self.msgtype = msgtype
        self.declared: int | None = None
        self.stored = 0
        self.qos: tuple[Qos, ...] = ()
        self.serialization = CDR
        self.connections: list[tuple[int, Connection]] = []
        self.type_hash = ""


class BagReader:
    """An open rosbag2 bag (module docstring: folder, storage-only folder or one file); a
    context manager.

    ``recover``: read truncated mcap files up to their last complete message (a warning says
    how much was recovered) instead of refusing them. ``warn``: where warnings go, one line
    each (default: the ``pioneer_push_predictor.bags.reader`` logger); they are also in
    ``info.warnings``.

    Raises:
        BagError: on opening, when the bag is missing or damaged.
    """

    def __init__(
        self, path: Path | str, *, recover: bool = False, warn: Warn | None = None
    ) -> None:
        self.path = Path(path)
        self.recover = recover
        self._warn_to = warn if warn is not None else logger.warning
        self._warnings: list[str] = []
        self._storages: list[Storage] = []
        self._tmp: tempfile.TemporaryDirectory | None = None
        self._typestore: Typestore | None = None
        self._problems: dict[str, str] = {}
        self.recoveries: dict[Path, Recovery] = {}
        try:
            metadata, files = self._locate()
            self._metadata = metadata
            self._compression = metadata.compression_mode if metadata is not None else ""
            for file in files:
                self._storages.append(self._open_storage(file))
            self._topics = self._gather(metadata)
            self.info = self._make_info(metadata, files)
        except BaseException:
            self.close()
            raise
        for line in self.info.warnings:
            self._warn_to(line)

    # ------------------------------------------------------------------ opening

    def _locate(self) -> tuple[BagMetadata | None, list[Path]]:
        path = self.path
        if not path.exists():
            msg = f"no bag at {path}"
            raise BagError(msg)
        if path.is_file() and path.name == METADATA_FILE:
            path = self.path = path.parent
        if path.is_file():
            if _suffix(path) not in STORAGE_SUFFIXES:
                msg = f"{path} is not a bag: give a bag folder, a .mcap or a .db3 file"
                raise BagError(msg)
            return None, self._decompressed([path])
        if (path / METADATA_FILE).is_file():
            try:
                metadata = read_metadata(path / METADATA_FILE, METADATA_FILE)
            except BagError as err:
                msg = f"cannot read bag {path}: {err}"
                raise BagError(msg) from err
            self._warnings.extend(f"bag {path}: {w}" for w in metadata.warnings)
            files = [path / name for name in metadata.files]
            missing = [f.name for f in files if not f.is_file()]
            if missing:
                msg = f"cannot read bag {path}: storage file(s) missing: {', '.join(missing)}"
                raise BagError(msg)
            if not files:
                found = storage_files(path)
                if found:  # rosbag2 lists none while a recording is still open
                    self._warnings.append(
                        f"bag {path}: metadata.yaml lists no storage files; reading the "
                        f"{len(found)} in the folder"
                    )
                files = found
            if metadata.compression_mode == "file":
                files = self._decompressed(files)
            return metadata, files
        files = storage_files(path)
        if not files:
            msg = f"{path} is not a bag: no metadata.yaml and no .mcap or .db3 file in it"
            raise BagError(msg)
        self._warnings.append(
            f"bag {path} has no metadata.yaml (the recording did not finish?): reading its "
            f"{len(files)} storage file(s) directly"
        )
        return None, self._decompressed(files)

    def _decompressed(self, files: list[Path]) -> list[Path]:
        """Files compressed as a whole (``x.mcap.zstd``) decompressed into a temporary folder."""
        out = []
        for file in files:
            if file.suffix != _ZSTD_SUFFIX:
                out.append(file)
                continue
            if self._tmp is None:
                self._tmp = tempfile.TemporaryDirectory(prefix="bag-")
            target = Path(self._tmp.name) / file.stem
            try:
                with file.open("rb") as raw, zstd.open(raw, "rb") as src, target.open("wb") as dst:
                    shutil.copyfileobj(src, dst)
            except (OSError, zstd.ZstdError) as err:
                msg = f"cannot read bag {self.path}: {file.name} does not decompress: {err}"
                raise BagError(msg) from err
            out.append(target)
        return out

    def _open_storage(self, file: Path) -> Storage:
        suffix = _suffix(file)
        if suffix not in STORAGE_SUFFIXES and self._metadata is not None:
            suffix = _PLUGIN_SUFFIX[self._metadata.storage]
        if suffix == ".db3":
            sqlite = Sqlite3Reader(file)
            try:
                sqlite.open()
            # rosbags and apsw report damage with many exception types.
            except Exception as err:
                msg = f"cannot read bag {self.path}: {file.name}: {_first_line(err)}"
                raise BagError(msg) from err
            return sqlite
        mcap = McapReader(file)
        try:
            mcap.open()
            return mcap
        except Exception as err:
            if not self.recover:
                raise BagError(self._mcap_damage(file, err)) from err
        recovering = RecoveringMcapReader(file)
        recovering.open()
        self.recoveries[file] = recovering.recovery
        self._warnings.append(f"bag {self.path}: {recovering.recovery.describe(file)}")
        return recovering

    def _mcap_damage(self, file: Path, err: BaseException) -> str:
        try:
            with file.open("rb") as f:
                head = f.read(len(MAGIC))
                size = f.seek(0, 2)
                f.seek(max(0, size - len(MAGIC)))
                tail = f.read()
        except OSError:
            head = tail = b""
        if head != MAGIC:
            return f"cannot read bag {self.path}: {file.name} is not an mcap file (no mcap magic)"
        if tail != MAGIC:
            return (
                f"cannot read bag {self.path}: {file.name} is truncated (no mcap footer: the "
                f"recording did not finish); `pioneer-push bag-recover {self.path} OUT` "
                "writes its complete messages into a new bag"
            )
        return f"cannot read bag {self.path}: {file.name}: {_first_line(err)}"

    def _gather(self, metadata: BagMetadata | None) -> dict[str, _Topic]:
        topics: dict[str, _Topic] = {}
        if metadata is not None:
            for t in metadata.topics:
                topic = topics.setdefault(t.name, _Topic(t.name, normal_type(t.msgtype)))
                topic.declared = (topic.declared or 0) + t.declared
                topic.qos = topic.qos or t.offered_qos
                topic.serialization = t.serialization_format or CDR
                topic.type_hash = topic.type_hash or t.type_hash
        for index, storage in enumerate(self._storages):
            for c in storage.connections:
                if c.topic not in topics:
                    topic = topics[c.topic] = _Topic(c.topic, normal_type(c.msgtype))
                    topic.serialization = getattr(c.ext, "serialization_format", CDR) or CDR
                    if metadata is not None:
                        topic.declared = 0
                topic = topics[c.topic]
                topic.stored += c.msgcount
                topic.connections.append((index, c))
                topic.qos = topic.qos or tuple(getattr(c.ext, "offered_qos_profiles", ()))
                topic.type_hash = topic.type_hash or c.digest
        return topics

    def _make_info(self, metadata: BagMetadata | None, files: list[Path]) -> BagInfo:
        counted = [s.metadata for s in self._storages if s.metadata.message_count]
        infos = tuple(
            TopicInfo(t.name, t.msgtype, t.stored, t.qos, t.declared, t.serialization)
            for t in self._topics.values()
        )
        if metadata is not None:
            self._check_counts(metadata, infos)
        storage = metadata.storage if metadata is not None else ""
        if not storage and files:
            storage = STORAGE_SUFFIXES.get(_suffix(files[0]), "unknown")
        return BagInfo(
            path=self.path,
            storage=storage,
            start_ns=min((m.start_time for m in counted), default=0),
            end_ns=max((m.end_time - 1 for m in counted), default=0),
            message_count=sum(t.count for t in infos),
            topics=infos,
            files=tuple(files),
            declared_count=metadata.message_count if metadata is not None else None,
            warnings=tuple(self._warnings),
            metadata_version=metadata.version if metadata is not None else None,
        )

    def _check_counts(self, metadata: BagMetadata, infos: tuple[TopicInfo, ...]) -> None:
        stored = sum(t.count for t in infos)
        off = [t for t in infos if t.declared is not None and t.declared != t.count]
        if stored == metadata.message_count and not off:
            return
        declared = metadata.message_count
        if stored < declared:
            how = f"only {stored}"
        elif stored > declared:
            how = f"{stored}, more than declared"
        else:
            how = f"{stored}, but per topic the counts differ"
        parts = [f"{t.name}: {t.declared} declared, {t.count} stored" for t in off]
        more = f"; {len(parts) - _WARN_TOPICS} more" if len(parts) > _WARN_TOPICS else ""
        detail = f" ({'; '.join(parts[:_WARN_TOPICS])}{more})" if parts else ""
        self._warnings.append(
            f"bag {self.path}: metadata.yaml declares {declared} messages, the storage files "
            f"hold {how}{detail}"
        )

    # ------------------------------------------------------------------ messages

    def messages(
        self,
        topics: Collection[str] | None = None,
        start_offset_ns: int = 0,
    ) -> Iterator[BagMessage]:
        """Messages in time order, optionally of some topics, from ``start_offset_ns`` on.

        Raises:
            BagError: a named topic is not in the bag, or the storage is damaged.
        """
        if topics is not None:
            for name in topics:
                self.info.topic(name)
        wanted = set(self._topics) if topics is None else set(topics)
        start = self.info.start_ns + start_offset_ns if start_offset_ns > 0 else None
        streams = []
        for storage in self._storages:
            connections = [c for c in storage.connections if c.topic in wanted]
            if connections:
                streams.append(self._stream(storage, connections, start))
        if not streams:
            return
        merged = streams[0] if len(streams) == 1 else heapq.merge(*streams)
        try:
            yield from merged
        except BagError:
            raise
        except Exception as err:  # see _open_storage: any failure here is a damaged storage
            msg = f"cannot read bag {self.path}: {_first_line(err)}"
            raise BagError(msg) from err

    def _stream(
        self, storage: Storage, connections: list[Connection], start: int | None
    ) -> Iterator[BagMessage]:
        per_message = self._compression == "message"
        types = {c.id: self._topics[c.topic].msgtype for c in connections}
        name = Path(str(storage.path)).name
        try:
            for connection, timestamp, data in storage.messages(connections, start, None):
                raw = zstd.decompress(data) if per_message else bytes(data)
                yield BagMessage(timestamp, connection.topic, types[connection.id], raw)
        except Exception as err:
            msg = f"cannot read bag {self.path}: {name}: {_first_line(err)}"
            raise BagError(msg) from err

    def count_messages(self, topics: Collection[str] | None = None) -> dict[str, int]:
        """``{topic: messages read}``, counted by reading every raw message (no types needed).

        Raises:
            BagError: as :meth:`messages` (a damaged storage).
        """
        names = list(self._topics) if topics is None else list(topics)
        counts = dict.fromkeys(names, 0)
        for message in self.messages(names):
            counts[message.topic] += 1
        return counts

    # ------------------------------------------------------------------ types

    def typestore(self) -> Typestore:
        """A typestore knowing every decodable type of the bag: the standard Jazzy types
        and this project's first, else the definition the bag stores."""
        if self._typestore is None:
            store = make_typestore()
            for topic in self._topics.values():
                problem = self._register(store, topic)
                if problem is not None:
                    self._problems[topic.name] = problem
            self._typestore = store
        return self._typestore

    def _register(self, store: Typestore, topic: _Topic) -> str | None:
        """Make ``topic``'s type known to ``store``; the reason it cannot be, or None."""
        msgtype = topic.msgtype
        if topic.serialization != CDR:
            return f"its serialization format is {topic.serialization!r}, not {CDR!r}"
        if msgtype not in store.fielddefs:
            definition = next(
                (c.msgdef for _i, c in topic.connections
                 if c.msgdef.format != MessageDefinitionFormat.NONE),
                None,
            )  # fmt: skip
            if definition is None:
                return "unknown type: not a standard Jazzy type and the bag stores no definition"
            try:
                types = _parse_definition(msgtype, definition.format, definition.data)
                store.register({k: v for k, v in types.items() if k not in store.fielddefs})
            except Exception as err:  # rosbags raises several error types for bad definitions
                text = " ".join(str(err).split())[:160] or type(err).__name__
                return f"its stored definition does not parse ({text})"
            if msgtype not in store.fielddefs:
                return "its stored definition does not define it"
        missing = [t for t in referenced_types(store, msgtype) if t not in store.fielddefs]
        if missing:
            return f"it uses unknown type(s) {', '.join(missing)}"
        return None

    def type_problems(self) -> dict[str, str]:
        """``{topic: why its messages cannot be decoded}`` for every topic that cannot be."""
        self.typestore()
        return dict(self._problems)

    def type_problem(self, topic: str) -> str | None:
        """Why ``topic``'s messages cannot be decoded here, or None when they can."""
        return self.type_problems().get(topic)

    def decode(self, message: BagMessage) -> Any:
        """The rosbags message object of ``message`` (for the pure core; no rclpy).

        Raises:
            BagError: the type cannot be decoded here, or the bytes do not decode.
        """
        store = self.typestore()
        problem = self._problems.get(message.topic)
        if problem is not None:
            msg = (
                f"bag {self.path}: {message.topic} ({message.msgtype}) cannot be decoded: "
                f"{problem}"
            )
            raise BagError(msg)
        try:
            return store.deserialize_cdr(message.data, message.msgtype)
        except Exception as err:
            msg = (
                f"bag {self.path}: a {message.msgtype} message on {message.topic} "
                f"does not decode: {_first_line(err)}"
            )
            raise BagError(msg) from err

    def definition(self, topic: str) -> tuple[str, str] | None:
        """``(definition text, type hash)`` of ``topic`` as the bag stores them, if it does."""
        t = self._topics[topic]
        for _i, c in t.connections:
            if c.msgdef.format != MessageDefinitionFormat.NONE:
                return c.msgdef.data, t.type_hash
        return None

    # ------------------------------------------------------------------ closing

    def close(self) -> None:
        storages, self._storages = self._storages, []
        for storage in storages:
            try:
                storage.close()
            except Exception:  # closing a half-opened storage: nothing more to do
                logger.debug("closing %s failed", storage, exc_info=True)
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self) -> BagReader:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _parse_definition(msgtype: str, fmt: MessageDefinitionFormat, text: str) -> dict:
    """rosbags type definitions from one stored definition (``.msg``, ``.srv`` or IDL)."""
    if fmt == MessageDefinitionFormat.IDL:
        return get_types_from_idl(text)
    package, kind, name = (msgtype.split("/") + ["", ""])[:3]
    if kind == "srv" and any(line.strip() == "---" for line in text.splitlines()):
        # rosbag2 stores a service's whole .srv text for its _Event (and _Request/_Response).
        parts = ("_Event", "_Request", "_Response")
        service = name.rsplit("_", 1)[0] if name.endswith(parts) else name
        return service_types(text, package, service)
    return get_types_from_msg(text, msgtype)


def read_info(path: Path | str, *, recover: bool = False, warn: Warn | None = None) -> BagInfo:
    """The summary of the bag at ``path``."""
    with BagReader(path, recover=recover, warn=warn) as reader:
        return reader.info
