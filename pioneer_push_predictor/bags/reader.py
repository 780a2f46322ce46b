"""Reading rosbag2 bags (mcap or sqlite3, any compression) into small typed records.

Every damage a bag can have — no ``metadata.yaml``, a truncated or corrupt storage
file, an unknown storage — surfaces as one :class:`BagError` with a readable message,
when the bag is opened or while its messages are read.
"""

from __future__ import annotations

from collections.abc import Collection, Iterator
from pathlib import Path
from types import TracebackType
from typing import NamedTuple

from rosbags.interfaces import ConnectionExtRosbag2, MessageDefinitionFormat, Qos
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_types_from_idl, get_types_from_msg
from rosbags.typesys.store import Typestore

from pioneer_push_predictor.bags.errors import BagError
from pioneer_push_predictor.bags.types import make_typestore


class TopicInfo(NamedTuple):
    """One recorded topic: its type, message count and the QoS its publishers offered."""

    name: str
    msgtype: str
    count: int
    offered_qos: tuple[Qos, ...]


class BagInfo(NamedTuple):
    """A bag's summary. Times in nanoseconds since the epoch (recording clock)."""

    path: Path
    storage: str
    start_ns: int
    end_ns: int
    message_count: int
    topics: tuple[TopicInfo, ...]

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_ns - self.start_ns)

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


def _describe(path: Path, err: BaseException) -> str:
    text = str(err).strip() or type(err).__name__
    return f"cannot read bag {path}: {text.splitlines()[0]}"


class BagReader:
    """An open rosbag2 bag (a directory with ``metadata.yaml``); a context manager.

    Raises:
        BagError: on opening, when the bag is missing or damaged.
    """

    def __init__(self, path: Path | str) -> None:
        self.path = Path(path)
        if not self.path.exists():
            msg = f"no bag at {self.path}"
            raise BagError(msg)
        if not self.path.is_dir():
            msg = f"{self.path} is not a rosbag2 bag directory (with metadata.yaml)"
            raise BagError(msg)
        self._typestore: Typestore | None = None
        try:
            self._reader = Reader(self.path)
            self._reader.open()
        # rosbags reports damage with many exception types (ReaderError, struct.error,
        # KeyError, apsw and zstd errors ...): all of them mean "this bag is unreadable".
        except Exception as err:
            raise BagError(_describe(self.path, err)) from err
        self._connections = list(self._reader.connections)
        self.info = self._make_info()

    def _make_info(self) -> BagInfo:
        topics: dict[str, TopicInfo] = {}
        for c in self._connections:
            ext = c.ext
            qos = tuple(ext.offered_qos_profiles) if isinstance(ext, ConnectionExtRosbag2) else ()
            known = topics.get(c.topic)
            if known is None:
                topics[c.topic] = TopicInfo(c.topic, c.msgtype, c.msgcount, qos)
            else:
                topics[c.topic] = known._replace(
                    count=known.count + c.msgcount, offered_qos=known.offered_qos + qos
                )
        count = self._reader.message_count
        return BagInfo(
            path=self.path,
            storage=self._storage_name(),
            start_ns=self._reader.start_time if count else 0,
            end_ns=self._reader.end_time if count else 0,
            message_count=count,
            topics=tuple(topics.values()),
        )

    def _storage_name(self) -> str:
        names = [p.name for p in self.path.iterdir()]
        if any(".mcap" in name for name in names):
            return "mcap"
        return "sqlite3" if any(".db3" in name for name in names) else "unknown"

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
        wanted = [c for c in self._connections if topics is None or c.topic in topics]
        if not wanted:
            return
        start = self.info.start_ns + start_offset_ns if start_offset_ns > 0 else None
        try:
            for connection, timestamp, data in self._reader.messages(wanted, start=start):
                yield BagMessage(timestamp, connection.topic, connection.msgtype, bytes(data))
        except Exception as err:  # see __init__: any failure here is a damaged storage
            raise BagError(_describe(self.path, err)) from err

    def typestore(self) -> Typestore:
        """A typestore knowing every type in the bag: its stored definitions, else ours."""
        if self._typestore is None:
            store = make_typestore()
            for c in self._connections:
                if c.msgtype in store.fielddefs:
                    continue
                try:
                    if c.msgdef.format == MessageDefinitionFormat.MSG:
                        store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
                    elif c.msgdef.format == MessageDefinitionFormat.IDL:
                        store.register(get_types_from_idl(c.msgdef.data))
                except Exception as err:
                    msg = f"bag {self.path}: unusable definition of {c.msgtype}: {err}"
                    raise BagError(msg) from err
            self._typestore = store
        return self._typestore

    def decode(self, message: BagMessage) -> object:
        """The rosbags message object of ``message`` (for the pure core; no rclpy).

        Raises:
            BagError: the type is unknown or the bytes do not decode.
        """
        store = self.typestore()
        if message.msgtype not in store.fielddefs:
            msg = f"bag {self.path}: unknown message type {message.msgtype} on {message.topic}"
            raise BagError(msg)
        try:
            return store.deserialize_cdr(message.data, message.msgtype)
        except Exception as err:
            msg = (
                f"bag {self.path}: a {message.msgtype} message on {message.topic} "
                f"does not decode: {err}"
            )
            raise BagError(msg) from err

    def close(self) -> None:
        self._reader.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def read_info(path: Path | str) -> BagInfo:
    """The summary of the bag at ``path``."""
    with BagReader(path) as reader:
        return reader.info
