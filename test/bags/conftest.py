"""Helpers for bag tests: numbered std_msgs/UInt32 messages written with the core writer."""

from __future__ import annotations

from pathlib import Path

import pytest

from pioneer_push_predictor.bags import BagWriter, Compression, Storage, make_typestore

UINT32 = "std_msgs/msg/UInt32"
STRING = "std_msgs/msg/String"
T0_NS = 1_700_000_000_000_000_000
STEP_NS = 10_000_000


@pytest.fixture(scope="session")
def typestore():
    return make_typestore()


def write_numbers(
    path: Path,
    n: int = 100,
    storage: Storage = Storage.MCAP,
    compression: Compression = Compression.NONE,
    typestore=None,
) -> Path:
    """A bag with ``/numbers`` (UInt32 i at T0 + i·10 ms) and ``/words`` every 10th."""
    store = typestore or make_typestore()
    with BagWriter(path, storage, compression, typestore=store) as writer:
        writer.add_topic("/numbers", UINT32)
        writer.add_topic("/words", STRING)
        for i in range(n):
            cls = store.types[UINT32]
            writer.write("/numbers", T0_NS + i * STEP_NS, store.serialize_cdr(cls(data=i), UINT32))
            if i % 10 == 0:
                word = store.types[STRING](data=f"word {i}")
                writer.write("/words", T0_NS + i * STEP_NS, store.serialize_cdr(word, STRING))
    return path


@pytest.fixture
def numbers_bag():
    """The :func:`write_numbers` factory, for tests (conftest is not importable)."""
    return write_numbers
