"""Writing rosbag2 bags (mcap or sqlite3) from serialized CDR messages.

The writer takes the bytes exactly as they came off the wire (no deserialize round
trip), the message definitions from a typestore, and the publishers' QoS profiles.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from enum import Enum
from pathlib import Path
from types import TracebackType
from typing import Any, Literal

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import Writer, WriterError
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode, StoragePlugin
from rosbags.typesys.store import Typestore

from pioneer_push_predictor.bags.errors import BagError
from pioneer_push_predictor.bags.types import (
    MsgLookup,
    ensure_type,
    make_typestore,
    message_definition,
)

#: The rosbag2 metadata version written (Jazzy's).
BAG_VERSION: Literal[9] = 9


class Storage(Enum):
    """Storage plugin of a bag (``metadata.yaml``'s ``storage_identifier``)."""

    MCAP = "mcap"
    SQLITE3 = "sqlite3"


class Compression(Enum):
    """Compression of a bag: mcap compresses its chunks, sqlite3 each message (rosbag2)."""

    NONE = "none"
    ZSTD = "zstd"


_PLUGINS = {Storage.MCAP: StoragePlugin.MCAP, Storage.SQLITE3: StoragePlugin.SQLITE3}
#: How ``--compression zstd`` is realised per storage, both readable by ``ros2 bag``:
#: mcap's own zstd chunks (also read by every mcap tool), rosbag2's per-message zstd.
_ZSTD_MODES = {Storage.MCAP: CompressionMode.STORAGE, Storage.SQLITE3: CompressionMode.MESSAGE}


class BagWriter:
    """A rosbag2 bag being written; a context manager, thread-safe.

    ``add_topic`` may be called at any time (topics discovered while recording);
    ``close`` writes the index and ``metadata.yaml`` and makes the bag complete.
    """

    def __init__(
        self,
        path: Path | str,
        storage: Storage = Storage.MCAP,
        compression: Compression = Compression.NONE,
        typestore: Typestore | None = None,
        lookup: MsgLookup | None = None,
    ) -> None:
        self.path = Path(path)
        if self.path.exists():
            msg = f"{self.path} already exists; not overwriting it (choose another path)"
            raise BagError(msg)
        self.storage = storage
        self.compression = compression
        self._typestore = typestore if typestore is not None else make_typestore()
        self._lookup = lookup
        self._writer = Writer(self.path, version=BAG_VERSION, storage_plugin=_PLUGINS[storage])
        if compression == Compression.ZSTD:
            self._writer.set_compression(_ZSTD_MODES[storage], CompressionFormat.ZSTD)
        self._connections: dict[str, Connection] = {}
        self._counts: dict[str, int] = {}
        self._lock = threading.Lock()
        self._closed = False
        try:
            self._writer.open()
        except (WriterError, OSError) as err:
            msg = f"cannot create bag {self.path}: {err}"
            raise BagError(msg) from err

    @property
    def topics(self) -> dict[str, str]:
        """``{topic: message type}`` of the topics added so far."""
        with self._lock:
            return {topic: c.msgtype for topic, c in self._connections.items()}

    @property
    def counts(self) -> dict[str, int]:
        """``{topic: messages written}``."""
        with self._lock:
            return dict(self._counts)

    def add_topic(
        self,
        topic: str,
        msgtype: str,
        offered_qos: Sequence[Qos] = (),
        *,
        definition: tuple[str, str] | None = None,
        serialization_format: str = "cdr",
    ) -> None:
        """Register ``topic`` (once) with its type's definition and the offered QoS.

        ``definition``: ``(text, type hash)`` to store as they are (e.g. copied from another
        bag); default: generated from the typestore.

        Raises:
            BagError: the type is unknown (not in the typestore, not found by lookup),
                or the topic was added before with another type.
        """
        with self._lock:
            self._check_open()
            known = self._connections.get(topic)
            if known is not None:
                if known.msgtype != msgtype:
                    msg = f"topic {topic} is recorded as {known.msgtype}, not {msgtype}"
                    raise BagError(msg)
                return
            if definition is None:
                ensure_type(self._typestore, msgtype, self._lookup)
                msgdef, rihs01 = message_definition(self._typestore, msgtype)
            else:
                msgdef, rihs01 = definition
            try:
                connection = self._writer.add_connection(
                    topic,
                    msgtype,
                    msgdef=msgdef,
                    rihs01=rihs01,
                    serialization_format=serialization_format,
                    offered_qos_profiles=list(offered_qos),
                )
            except WriterError as err:
                msg = f"cannot add topic {topic} to {self.path}: {err}"
                raise BagError(msg) from err
            self._connections[topic] = connection
            self._counts[topic] = 0

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> None:
        """Append one serialized (CDR) message received at ``timestamp_ns`` (ns since epoch)."""
        with self._lock:
            self._check_open()
            connection = self._connections.get(topic)
            if connection is None:
                msg = f"topic {topic} was not added to {self.path}"
                raise BagError(msg)
            self._writer.write(connection, timestamp_ns, bytes(data))
            self._counts[topic] += 1

    def flush(self) -> None:
        """Put everything written so far into the file, so that a recording killed later
        (SIGKILL, power loss) keeps it: mcap closes its pending chunk (otherwise written
        only every 1 MiB) and flushes the file; sqlite3 commits. The bag stays open; a
        killed one is read back with ``bag-recover``. Uses the storage objects of the pinned
        ``rosbags``; a no-op for storages it does not know."""
        with self._lock:
            if self._closed:
                return
            storage: Any = getattr(self._writer, "storage", None)
            try:
                chunk = getattr(storage, "chunk", None)
                if chunk is not None and hasattr(storage, "close_chunk"):  # mcap
                    if chunk.bio.tell():
                        storage.close_chunk()
                    storage.bio.flush()
                elif hasattr(storage, "conn"):  # sqlite3
                    storage.conn.commit()
            except (OSError, ValueError) as err:
                msg = f"cannot flush bag {self.path}: {err}"
                raise BagError(msg) from err

    def close(self) -> None:
        """Write the summary and ``metadata.yaml``; the bag is complete afterwards. Idempotent."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            try:
                self._writer.close()
            except (WriterError, OSError) as err:
                msg = f"cannot finish bag {self.path}: {err}"
                raise BagError(msg) from err

    def _check_open(self) -> None:
        if self._closed:
            msg = f"bag {self.path} is closed"
            raise BagError(msg)

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
