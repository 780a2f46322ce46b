"""Rewriting what a damaged bag still holds into a new, complete bag (``pioneer-push
bag-recover``).

:func:`recover_bag` opens the bag with ``recover=True`` (truncated mcap files are read up
to their last complete message, :mod:`pioneer_push_predictor.bags.recover`) and writes every
message it reads, bytes unchanged, into a new bag with each topic's type, stored definition,
offered QoS and serialization format; the new bag has its index, footer and
``metadata.yaml``, so every tool reads it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from pioneer_push_predictor.bags.errors import BagError
from pioneer_push_predictor.bags.reader import BagReader, Warn
from pioneer_push_predictor.bags.types import message_definition
from pioneer_push_predictor.bags.writer import BagWriter, Compression, Storage


@dataclass(frozen=True)
class RecoveredBag:
    """What :func:`recover_bag` wrote: messages per topic, topics it could not write (with
    the reason), and per damaged storage file what was recovered (one line each)."""

    path: Path
    written: dict[str, int] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    recoveries: tuple[str, ...] = ()

    @property
    def total(self) -> int:
        return sum(self.written.values())


def _definition(reader: BagReader, topic: str, msgtype: str) -> tuple[str, str]:
    """``(text, type hash)`` to write for ``topic``: the bag's own, with a hash computed when
    the bag has none (mcap files keep no hashes; ``metadata.yaml`` does)."""
    stored = reader.definition(topic)
    store = reader.typestore()
    if stored is not None and stored[1]:
        return stored
    if reader.type_problem(topic) is not None:
        if stored is None:
            msg = "the bag stores no definition of its type"
        else:
            msg = "its type's hash cannot be computed (its definition does not parse here)"
        raise BagError(msg)
    text, rihs01 = message_definition(store, msgtype)
    return (stored[0] if stored is not None else text), rihs01


def recover_bag(
    source: Path | str,
    out: Path | str,
    storage: Storage = Storage.MCAP,
    compression: Compression = Compression.NONE,
    warn: Warn | None = None,
) -> RecoveredBag:
    """Write every message readable from ``source`` into a new bag at ``out``.

    Raises:
        BagError: ``source`` cannot be read at all, or ``out`` exists or cannot be written.
    """
    out = Path(out)
    with BagReader(source, recover=True, warn=warn) as reader:
        recoveries = tuple(r.describe(f) for f, r in reader.recoveries.items())
        written: dict[str, int] = {}
        skipped: dict[str, str] = {}
        with BagWriter(out, storage, compression, typestore=reader.typestore()) as writer:
            for t in reader.info.topics:
                try:
                    definition = _definition(reader, t.name, t.msgtype)
                except BagError as err:
                    skipped[t.name] = str(err)
                    continue
                writer.add_topic(
                    t.name,
                    t.msgtype,
                    t.offered_qos,
                    definition=definition,
                    serialization_format=t.serialization_format,
                )
                written[t.name] = 0
            for message in reader.messages(list(written)):
                writer.write(message.topic, message.timestamp_ns, message.data)
                written[message.topic] += 1
    return RecoveredBag(out, written, skipped, recoveries)
