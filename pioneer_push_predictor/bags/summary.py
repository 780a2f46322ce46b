"""What a bag holds, checked by reading it (``pioneer-push bag-info``): per topic its type,
the count ``metadata.yaml`` declares, the count read, and the QoS its publishers offered;
as a JSON-ready dict or as a table."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pioneer_push_predictor.bags.qos import describe_qos, qos_to_dict
from pioneer_push_predictor.bags.reader import BagInfo, BagReader


@dataclass(frozen=True)
class BagSummary:
    """``info`` of the bag, ``read`` messages counted per topic by reading every raw
    message, and ``problems`` ``{topic: why its messages cannot be decoded here}``."""

    info: BagInfo
    read: dict[str, int]
    problems: dict[str, str]

    @classmethod
    def of(cls, bag: str | Path, recover: bool = False, warn: Any = None) -> BagSummary:
        """Read the bag (``recover``: a truncated mcap up to its last complete message);
        raises :class:`~pioneer_push_predictor.bags.BagError`."""
        with BagReader(bag, recover=recover, warn=warn) as reader:
            return cls(reader.info, reader.count_messages(), reader.type_problems())

    def topics(self) -> list[dict[str, Any]]:
        """Per topic ``{"name", "type", "declared", "read", "qos": [profiles]}``."""
        return [
            {
                "name": t.name,
                "type": t.msgtype,
                "declared": t.declared,
                "read": self.read[t.name],
                "qos": [qos_to_dict(q) for q in t.offered_qos],
            }
            for t in self.info.topics
        ]

    def to_dict(self) -> dict[str, Any]:
        """``{"storage", "duration" (s), "topics": [...]}`` (``bag-info --json``)."""
        return {
            "storage": self.info.storage,
            "duration": self.info.duration_ns / 1e9,
            "topics": self.topics(),
        }

    def mismatch(self) -> str | None:
        """None when every declared count was read, else one line saying what differs
        (empty when the reader already warned with the counts)."""
        off = [
            t for t in self.topics() if t["declared"] is not None and t["declared"] != t["read"]
        ]
        if not off:
            return None
        if any(t.declared is not None and t.declared != t.count for t in self.info.topics):
            return ""  # the reader's warning gave the counts
        declared = sum(t["declared"] for t in off)
        got = sum(t["read"] for t in off)
        names = ", ".join(t["name"] for t in off[:3]) + (", ..." if len(off) > 3 else "")
        return f"read {got} messages where metadata.yaml declares {declared} ({names})"

    def table(self) -> str:
        """The readable form: storage, files, duration, counts, and a row per topic."""
        info, topics = self.info, self.topics()
        files = ", ".join(f.name for f in info.files)
        version = (
            f", metadata.yaml version {info.metadata_version}" if info.metadata_version else ""
        )
        if info.metadata_version is None:
            version = ", no metadata.yaml"
        total_read = sum(t["read"] for t in topics)
        declared = "—" if info.declared_count is None else str(info.declared_count)
        lines = [
            f"bag:       {info.path}",
            f"storage:   {info.storage} ({len(info.files)} file(s): {files}){version}",
            f"duration:  {info.duration_ns / 1e9:.3f} s, from {_when(info.start_ns)}",
            f"messages:  {total_read} read, {declared} declared",
        ]
        if not topics:
            lines.append("topics:    none")
            return "\n".join(lines)
        name_w = max(len("topic"), *(len(t["name"]) for t in topics))
        type_w = max(len("type"), *(len(t["type"]) for t in topics))
        lines.append(
            f"{'topic':<{name_w}}  {'type':<{type_w}}  {'declared':>8}  {'read':>8}  offered QoS"
        )
        for t, info_t in zip(topics, info.topics, strict=True):
            count = "—" if t["declared"] is None else str(t["declared"])
            qos = describe_qos(info_t.offered_qos)
            lines.append(
                f"{t['name']:<{name_w}}  {t['type']:<{type_w}}  {count:>8}  {t['read']:>8}  {qos}"
            )
        lines += [f"cannot decode {name} here: {why}" for name, why in self.problems.items()]
        return "\n".join(lines)


def _when(ns: int) -> str:
    if not ns:
        return "—"
    stamp = time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime(ns // 1_000_000_000))
    return f"{stamp}.{ns % 1_000_000_000 // 1_000_000:03d} UTC"
