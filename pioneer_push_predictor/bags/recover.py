"""Reading what is left of a truncated mcap file (a recording that never closed its bag).

An mcap file is written front to back: header, then schema, channel and message records,
mostly inside chunks, and only at the end the index and footer. A recorder that is killed
or loses power leaves a file without its end; rosbags' reader (and ``ros2 bag``) refuse it
("File end magic is invalid."). :class:`RecoveringMcapReader` walks the records from the
front instead and keeps every *complete* message: those of complete chunks, and those of
the last, cut chunk whose bytes (uncompressed, or decompressed as far as the zstd or lz4
stream goes) are all there. It has the interface of rosbags' per-file readers
(``connections``, ``metadata``, ``messages``), so the bag reader uses it in their place.

Record layout (mcap spec): ``opcode u8, length u64, body``; a message body is ``channel
u16, sequence u32, log_time u64, publish_time u64, data``; a chunk body is ``start u64, end
u64, uncompressed size u64, crc u32, compression string, records length u64, records``.
"""

from __future__ import annotations

import mmap
import struct
import sys
from collections import defaultdict
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import BinaryIO, NamedTuple

from lz4.frame import LZ4FrameDecompressor  # type: ignore[import-untyped]
from rosbags.interfaces import Connection, ConnectionExtRosbag2
from rosbags.rosbag2.metadata import ReaderMetadata
from rosbags.rosbag2.storage_mcap import Channel, Schema, decompress, get_msgdef, get_qos

if sys.version_info >= (3, 14):  # pragma: no cover - rosbags' own choice of zstd module
    from compression import zstd
else:
    from backports import zstd

from pioneer_push_predictor.bags.errors import BagError

MAGIC = b"\x89MCAP0\r\n"
_HEADER, _FOOTER, _SCHEMA, _CHANNEL, _MESSAGE, _CHUNK, _DATA_END = 1, 2, 3, 4, 5, 6, 15
_RECORD = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")
_CHUNK_HEAD = struct.Struct("<QQQI")
_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
MAXSIZE = 2**63 - 1


class Recovery(NamedTuple):
    """What a recovering read found: complete messages, where the usable part ends (byte
    offset) in a file of ``size`` bytes, and whether the file ended cleanly after all."""

    messages: int
    usable_bytes: int
    size: int
    complete: bool

    def describe(self, path: Path) -> str:
        if self.complete:
            return f"{path.name} is complete ({self.messages} messages)"
        lost = self.size - self.usable_bytes
        return (
            f"{path.name} ends mid-record: {self.messages} complete messages recovered from "
            f"the first {self.usable_bytes} of {self.size} bytes ({lost} bytes lost)"
        )


class _Cursor:
    """Reads little-endian fields from a buffer; raises IndexError past its end."""

    def __init__(self, buf: memoryview) -> None:
        self.buf = buf
        self.pos = 0

    def take(self, n: int) -> memoryview:
        if self.pos + n > len(self.buf):
            raise IndexError
        out = self.buf[self.pos : self.pos + n]
        self.pos += n
        return out

    def unpack(self, fmt: struct.Struct) -> tuple:
        return fmt.unpack(self.take(fmt.size))

    def string(self) -> str:
        (n,) = self.unpack(_U32)
        return bytes(self.take(n)).decode()

    def blob(self) -> bytes:
        (n,) = self.unpack(_U32)
        return bytes(self.take(n))


def _records(buf: memoryview) -> Iterator[tuple[int, memoryview, int]]:
    """``(opcode, body, end offset)`` of each complete record; stops at the first cut one."""
    pos = 0
    while pos + _RECORD.size <= len(buf):
        op, length = _RECORD.unpack_from(buf, pos)
        start = pos + _RECORD.size
        if start + length > len(buf):
            return
        yield op, buf[start : start + length], start + length
        pos = start + length


def _partial_chunk(body: memoryview) -> bytes:
    """The decompressed prefix of a cut chunk's records (may end mid-record)."""
    cursor = _Cursor(body)
    try:
        cursor.unpack(_CHUNK_HEAD)
        compression = cursor.string()
        cursor.unpack(_U64)
    except (IndexError, UnicodeDecodeError):
        return b""
    data = bytes(body[cursor.pos :])
    try:
        if compression == "":
            return data
        if compression == "zstd":
            return zstd.ZstdDecompressor().decompress(data)
        if compression == "lz4":
            return LZ4FrameDecompressor().decompress(data)
    except Exception:  # a damaged stream: nothing usable from this chunk
        return b""
    return b""


def _whole_chunk(body: memoryview) -> bytes:
    cursor = _Cursor(body)
    _start, _end, size, crc = cursor.unpack(_CHUNK_HEAD)
    compression = cursor.string()
    (length,) = cursor.unpack(_U64)
    return decompress(bytes(cursor.take(length)), compression, size, crc)


#: One batch of messages, ``(log time ns, channel id, data)``: a chunk's, or one message.
Batch = list[tuple[int, int, memoryview]]


class RecoveringMcapReader:
    """A rosbags-style reader of an mcap file that may lack its end (module docstring)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.connections: list[Connection] = []
        self.metadata = ReaderMetadata(0, MAXSIZE, 0, 0, None, None, None, None)
        self.recovery = Recovery(0, 0, 0, False)
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._schema_of: dict[int, int] = {}
        self._file: BinaryIO | None = None
        self._map: mmap.mmap | None = None
        self._end = (0, False)

    def open(self) -> None:
        """Scan the file once: schemas, channels, per-channel counts, where it stops.

        Raises:
            BagError: the file cannot be opened or is not an mcap file at all.
        """
        try:
            self._file = file = self.path.open("rb")
            size = self.path.stat().st_size
            if size < len(MAGIC) or file.read(len(MAGIC)) != MAGIC:
                msg = f"{self.path} is not an mcap file (no mcap magic at its start)"
                raise BagError(msg)
            self._map = mmap.mmap(file.fileno(), 0, access=mmap.ACCESS_READ)
        except OSError as err:
            self.close()
            msg = f"cannot open {self.path}: {err}"
            raise BagError(msg) from err
        except BagError:
            self.close()
            raise
        counts: dict[int, int] = defaultdict(int)
        lo, hi = MAXSIZE, 0
        for batch in self._walk(definitions=True):
            for log_time, channel, _data in batch:
                counts[channel] += 1
                lo, hi = min(lo, log_time), max(hi, log_time)
        usable, complete = self._end
        total = sum(counts.values())
        self.recovery = Recovery(total, usable, size, complete)
        self.connections = [
            Connection(
                cid,
                channel.topic,
                channel.schema,
                get_msgdef(self._schemas.get(self._schema_of[cid])),
                "",
                counts.get(cid, 0),
                ConnectionExtRosbag2(channel.message_encoding, get_qos(channel.metadata)),
                self,
            )
            for cid, channel in self._channels.items()
        ]
        self.metadata = self.metadata._replace(
            duration=hi - lo + 1 if total else 0,
            start_time=lo if total else MAXSIZE,
            end_time=hi + 1 if total else 0,
            message_count=total,
        )

    def _walk(self, definitions: bool = False) -> Iterator[Batch]:
        """The file's messages, batch by batch; sets ``_end`` = (bytes usable, ended
        cleanly) when done. ``definitions``: also collect schemas and channels."""
        assert self._map is not None
        buf = memoryview(self._map)
        usable = len(MAGIC)
        for op, body, end in _records(buf[usable:]):
            if op in (_DATA_END, _FOOTER):
                self._end = (len(MAGIC) + end, True)
                return
            if op == _CHUNK:
                try:
                    inner = memoryview(_whole_chunk(body))
                except Exception:  # a damaged complete chunk: the usable part ends before it
                    self._end = (usable, False)
                    return
                yield self._inner(inner, definitions)
            else:
                yield self._record(op, body, definitions)
            usable = len(MAGIC) + end
        # Stopped at a cut record: a cut chunk may still hold whole messages.
        rest = buf[usable:]
        if len(rest) >= _RECORD.size and rest[0] == _CHUNK:
            yield self._inner(memoryview(_partial_chunk(rest[_RECORD.size :])), definitions)
        self._end = (usable, False)

    def _inner(self, buf: memoryview, definitions: bool) -> Batch:
        batch: Batch = []
        for op, body, _end in _records(buf):
            batch.extend(self._record(op, body, definitions))
        batch.sort(key=lambda row: row[0])
        return batch

    def _record(self, op: int, body: memoryview, definitions: bool) -> Batch:
        try:
            if op == _MESSAGE:
                channel, _seq, log_time, _pub = _MESSAGE_HEAD.unpack_from(body, 0)
                return [(log_time, channel, body[_MESSAGE_HEAD.size :])]
            if definitions and op == _SCHEMA:
                cursor = _Cursor(body)
                (sid,) = cursor.unpack(_U16)
                self._schemas[sid] = Schema(
                    sid, cursor.string(), cursor.string(), cursor.blob().decode()
                )
            elif definitions and op == _CHANNEL:
                cursor = _Cursor(body)
                cid, sid = cursor.unpack(_U16)[0], cursor.unpack(_U16)[0]
                schema = self._schemas.get(sid)
                name = schema.name if schema is not None else "__schemaless__"
                self._channels[cid] = Channel(
                    cid, name, cursor.string(), cursor.string(), cursor.blob()
                )
                self._schema_of[cid] = sid
        except (IndexError, struct.error, UnicodeDecodeError):
            pass  # a malformed record inside a complete one: skip it
        return []

    def messages(
        self,
        connections: Collection[Connection],
        start: int | None = None,
        stop: int | None = None,
    ) -> Iterator[tuple[Connection, int, bytes]]:
        """The complete messages of ``connections`` in file order (each chunk's sorted by
        time), from ``start`` (ns, inclusive) to ``stop`` (exclusive)."""
        assert self._map is not None, "open() first"
        wanted = {c.id: c for c in connections}
        lo = 0 if start is None else start
        hi = MAXSIZE if stop is None else stop
        for batch in self._walk():
            for log_time, channel, data in batch:
                if channel in wanted and lo <= log_time < hi:
                    yield wanted[channel], log_time, bytes(data)

    def close(self) -> None:
        if self._map is not None:
            try:
                self._map.close()
            except BufferError:  # a message view is still referenced; the GC closes it
                pass
            self._map = None
        if self._file is not None:
            self._file.close()
            self._file = None
