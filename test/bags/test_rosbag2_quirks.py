"""The quirks of bags written by ``ros2 bag``, each reproduced with a bag the test writes
(rosbags' writer, sqlite3 and the mcap library directly; see ``rosbag2_like.py``) and read
back with :class:`BagReader`, checked against an independent reader."""

from __future__ import annotations

import io
import logging
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType
from rosbag2_like import (
    LEGACY_INFINITE,
    ZERO,
    independent_counts,
    patch_metadata_qos,
    qos_dict,
    qos_string,
    write_mcap,
    write_metadata,
    write_old_sqlite3,
)
from rosbags.rosbag2 import Reader as RosbagsReader

from pioneer_push_predictor.bags import (
    DEFAULT_QOS,
    BagError,
    BagReader,
    BagWriter,
    Compression,
    Storage,
    find_bags,
    make_typestore,
    read_info,
    recover_bag,
    service_types,
)

STORE = make_typestore()
STRING = "std_msgs/msg/String"
UINT32 = "std_msgs/msg/UInt32"
T0 = 1_700_000_000_000_000_000
MS = 1_000_000
STRING_DEF = "string data\n"


def _string(text: str) -> bytes:
    return bytes(STORE.serialize_cdr(STORE.types[STRING](data=text), STRING))


def _uint32(i: int) -> bytes:
    return bytes(STORE.serialize_cdr(STORE.types[UINT32](data=i), UINT32))


def _numbers_bag(path: Path, n: int, storage: Storage, qos=(DEFAULT_QOS,)) -> Path:
    with BagWriter(path, storage, typestore=STORE) as writer:
        writer.add_topic("/numbers", UINT32, qos)
        writer.add_topic("/words", STRING, qos)
        for i in range(n):
            writer.write("/numbers", T0 + i * MS, _uint32(i))
            if i % 10 == 0:
                writer.write("/words", T0 + i * MS, _string(f"word {i}"))
    return path


def _rosbags_count(bag: Path) -> int:
    with RosbagsReader(bag) as reader:
        return sum(1 for _ in reader.messages())


def _read_all(bag: Path, **kwargs) -> list:
    with BagReader(bag, **kwargs) as reader:
        return list(reader.messages())


# --- QoS in the storage file differs from metadata.yaml -----------------------------


@pytest.mark.parametrize("storage", list(Storage))
@pytest.mark.parametrize(
    ("case", "storage_qos", "metadata_qos"),
    [
        # rosbag2 ≤ Humble: the storage's deadline 0, metadata.yaml's "infinite" as 2^31 - 1 s.
        ("deadline", (DEFAULT_QOS,), [qos_dict(deadline=LEGACY_INFINITE)]),
        # metadata.yaml with an empty offered-QoS list, the storage with a profile ...
        ("empty in metadata", (DEFAULT_QOS,), []),
        # ... and the storage with none (rosbag2's converted bags), metadata.yaml with one.
        ("empty in storage", (), [qos_dict(deadline=ZERO)]),
    ],
)
def test_qos_mismatch_loses_nothing(tmp_path, storage, case, storage_qos, metadata_qos):
    n = 50
    bag = _numbers_bag(tmp_path / "bag", n, storage, storage_qos)
    patch_metadata_qos(bag, {"/numbers": metadata_qos, "/words": metadata_qos})
    assert _rosbags_count(bag) == 0, "the bag reproduces the quirk: rosbags reads none"
    expected = independent_counts(bag)
    assert expected == {"/numbers": n, "/words": n // 10}
    messages = _read_all(bag)
    got = {t: sum(m.topic == t for m in messages) for t in expected}
    assert got == expected
    with BagReader(bag) as reader:
        values = [reader.decode(m).data for m in reader.messages(["/numbers"])]
        assert values == list(range(n))
        assert reader.info.warnings == ()  # nothing is missing: no warning
        declared = {t.name: t.declared for t in reader.info.topics}
        assert declared == {"/numbers": n, "/words": n // 10}


def test_qos_of_metadata_is_reported_when_it_parses(tmp_path):
    bag = _numbers_bag(tmp_path / "bag", 5, Storage.MCAP, ())
    patch_metadata_qos(bag, {"/numbers": [qos_dict(deadline=LEGACY_INFINITE, reliability=2)]})
    info = read_info(bag)
    (qos,) = info.topic("/numbers").offered_qos
    assert qos.reliability.name == "BEST_EFFORT"
    assert qos.deadline.sec == LEGACY_INFINITE["sec"]


# --- per-topic types: a service-event topic beside plain ones ----------------------

SRV = "string question\n---\nstring answer\nint32 count\n"
BROKEN_DEF = "int32 x\nuint8[ broken\n"
NESTED_DEF = "acme_msgs/Thing thing\n"  # parses, but uses a type defined nowhere


def _service_bag(tmp_path: Path, with_metadata: bool) -> tuple[Path, dict]:
    """An mcap bag (mcap library) with plain String topics, a service-event topic whose
    stored definition is the whole ``.srv`` text (as rosbag2 stores it), and a topic whose
    definition does not parse."""
    store = make_typestore()
    store.register(service_types(SRV, "demo_srvs", "Ask"))
    event_type = "demo_srvs/srv/Ask_Event"
    t = store.types
    info = t["service_msgs/msg/ServiceEventInfo"](
        event_type=1,
        stamp=t["builtin_interfaces/msg/Time"](sec=1, nanosec=2),
        client_gid=np.arange(16, dtype=np.uint8),
        sequence_number=7,
    )
    event = t[event_type](
        info=info,
        request=[],
        response=[t["demo_srvs/srv/Ask_Response"](answer="yes", count=3)],
    )
    qos = qos_string([qos_dict()])
    channels = [
        ("/chatter", STRING, STRING_DEF, qos),
        ("/ask/_service_event", event_type, SRV, qos),
        ("/broken", "demo_msgs/msg/Broken", BROKEN_DEF, qos),
        ("/chatter2", STRING, STRING_DEF, qos),
        ("/thing", "demo_msgs/msg/Holder", NESTED_DEF, qos),
    ]
    rows = []
    for i in range(10):
        rows.append((0, T0 + i * MS, _string(f"hello {i}")))
        rows.append((3, T0 + i * MS + 1, _string(f"again {i}")))
    event_bytes = bytes(store.serialize_cdr(event, event_type))
    rows += [(1, T0 + 20 * MS, event_bytes), (2, T0 + 21 * MS, b"\x00\x01\x00\x00\x05")]
    rows += [(4, T0 + 22 * MS, b"\x00\x01\x00\x00\x05")]
    rows.sort(key=lambda r: r[1])
    bag = tmp_path / "service_bag"
    bag.mkdir()
    write_mcap(bag / "service_bag_0.mcap", channels, rows)
    if with_metadata:
        counts = {0: 10, 1: 1, 2: 1, 3: 10, 4: 1}
        topics = [(c[0], c[1], counts[k], c[3]) for k, c in enumerate(channels)]
        write_metadata(bag, "mcap", ["service_bag_0.mcap"], topics, T0, 22 * MS, version=8)
    return bag, {"event": event}


@pytest.mark.parametrize("with_metadata", [True, False])
def test_one_bad_type_blocks_no_other_topic(tmp_path, with_metadata):
    bag, _ = _service_bag(tmp_path, with_metadata)
    with BagReader(bag) as reader:
        problems = reader.type_problems()
        assert set(problems) == {"/broken", "/thing"}
        assert problems["/broken"].startswith("its stored definition does not parse")
        assert problems["/thing"] == "it uses unknown type(s) acme_msgs/msg/Thing"
        assert all("\n" not in why for why in problems.values())
        decoded = {}
        for m in reader.messages():
            if m.topic in problems:
                with pytest.raises(BagError, match=rf"{m.topic} \({m.msgtype}\) cannot be"):
                    reader.decode(m)
                continue
            decoded.setdefault(m.topic, []).append(reader.decode(m))
    assert [m.data for m in decoded["/chatter"]] == [f"hello {i}" for i in range(10)]
    assert [m.data for m in decoded["/chatter2"]] == [f"again {i}" for i in range(10)]
    (event,) = decoded["/ask/_service_event"]
    assert event.info.sequence_number == 7 and list(event.info.client_gid) == list(range(16))
    assert event.request == [] and event.response[0].answer == "yes"
    assert event.response[0].count == 3


def test_unknown_types_without_definitions_in_an_old_sqlite3_bag(tmp_path):
    bag = tmp_path / "old"
    bag.mkdir()
    qos = qos_string([qos_dict(deadline=LEGACY_INFINITE)])
    topics = [("/chatter", STRING, qos), ("/bumper", "acme_msgs/msg/Bumper", qos)]
    rows = [(0, T0 + i * MS, _string(f"hi {i}")) for i in range(5)]
    rows += [(1, T0 + i * MS, b"\x00\x01\x00\x00\x01") for i in range(3)]
    write_old_sqlite3(bag / "old_0.db3", topics, rows)
    write_metadata(
        bag, "sqlite3", ["old_0.db3"],
        [("/chatter", STRING, 5, qos), ("/bumper", "acme_msgs/msg/Bumper", 3, qos)],
        T0, 4 * MS, version=4,
    )  # fmt: skip
    with BagReader(bag) as reader:
        assert reader.count_messages() == {"/chatter": 5, "/bumper": 3}
        assert reader.type_problems() == {
            "/bumper": "unknown type: not a standard Jazzy type and the bag stores no definition"
        }
        texts = [reader.decode(m).data for m in reader.messages(["/chatter"])]
    assert texts == [f"hi {i}" for i in range(5)]


def test_old_two_part_type_names_are_normalised(tmp_path):
    path = tmp_path / "old.db3"
    write_old_sqlite3(path, [("/chatter", "std_msgs/String", "")], [(0, T0, _string("x"))])
    with BagReader(path) as reader:
        (m,) = reader.messages()
        assert m.msgtype == STRING and reader.decode(m).data == "x"


# --- single storage files, split bags, no metadata.yaml -----------------------------


@pytest.mark.parametrize("storage", list(Storage))
def test_single_storage_file_is_a_bag(tmp_path, storage):
    bag = _numbers_bag(tmp_path / "bag", 30, storage)
    (file,) = [p for p in bag.iterdir() if p.suffix in (".mcap", ".db3")]
    alone = tmp_path / f"alone{file.suffix}"
    shutil.copy(file, alone)
    info = read_info(alone)
    assert info.storage == storage.value and info.declared_count is None
    assert {t.name: t.count for t in info.topics} == independent_counts(alone)
    assert len(_read_all(alone)) == 33
    assert find_bags([alone, bag]) == [alone, bag]
    assert find_bags([tmp_path]) == [alone, bag]  # a folder of bags


def test_storage_files_without_metadata_are_read_with_a_warning(tmp_path, caplog):
    bag = _numbers_bag(tmp_path / "bag", 20, Storage.MCAP)
    (bag / "metadata.yaml").unlink()
    with caplog.at_level(logging.WARNING):
        messages = _read_all(bag)
    assert len(messages) == 22
    assert "has no metadata.yaml" in caplog.text


def test_split_bag_is_merged_in_time_order(tmp_path):
    """Two storage files (as ``ros2 bag record --max-bag-size`` splits), interleaved times."""
    parts = []
    for k in range(2):
        with BagWriter(tmp_path / f"part{k}", Storage.MCAP, typestore=STORE) as writer:
            writer.add_topic("/numbers", UINT32)
            for i in range(k, 40, 2):
                writer.write("/numbers", T0 + i * MS, _uint32(i))
        parts.append(next((tmp_path / f"part{k}").glob("*.mcap")))
    bag = tmp_path / "split"
    bag.mkdir()
    names = []
    for k, part in enumerate(parts):
        names.append(f"split_{k}.mcap")
        shutil.copy(part, bag / names[-1])
    write_metadata(bag, "mcap", names, [("/numbers", UINT32, 40, "")], T0, 39 * MS, version=5)
    with BagReader(bag) as reader:
        values = [reader.decode(m).data for m in reader.messages()]
        assert reader.info.files == tuple(bag / n for n in names)
    assert values == list(range(40))


# --- declared vs read ---------------------------------------------------------------


def test_fewer_messages_than_declared_is_a_warning_with_the_counts(tmp_path):
    bag = _numbers_bag(tmp_path / "bag", 7, Storage.MCAP)
    path = bag / "metadata.yaml"
    doc = yaml.safe_load(path.read_text())
    info = doc["rosbag2_bagfile_information"]
    info["message_count"] = 701
    info["topics_with_message_count"][0]["message_count"] = 700
    path.write_text(yaml.safe_dump(doc))
    warnings: list[str] = []
    with BagReader(bag, warn=warnings.append) as reader:
        assert len(list(reader.messages())) == 8
        assert reader.info.missing_messages == 693
    (line,) = warnings
    assert "metadata.yaml declares 701 messages, the storage files hold only 8" in line
    assert "/numbers: 700 declared, 7 stored" in line


# --- metadata.yaml errors: one line naming the file and the field -------------------


@pytest.mark.parametrize(
    ("edit", "expected"),
    [
        (lambda info: info.update(version="nine"),
         "metadata.yaml: field 'version' must be an integer, got 'nine'"),
        (lambda info: info.pop("storage_identifier"),
         "metadata.yaml: field 'storage_identifier' is missing"),
        (lambda info: info["duration"].update(nanoseconds="long"),
         "field 'duration.nanoseconds' must be an integer, got 'long'"),
        (lambda info: info["topics_with_message_count"][1]["topic_metadata"].pop("type"),
         "field 'topics_with_message_count[1].topic_metadata.type' is missing"),
        (lambda info: info.update(storage_identifier="rosbag_v1"),
         "field 'storage_identifier' is 'rosbag_v1': only mcap, sqlite3 can be read"),
        (lambda info: info.update(compression_mode="FILE", compression_format="lz4"),
         "field 'compression_format' is 'lz4': only zstd compression is read"),
    ],
    ids=["version-nine", "no-storage", "bad-duration", "topic-without-type", "rosbag1",
         "lz4-files"],
)  # fmt: skip
def test_bad_metadata_fields(tmp_path, edit, expected):
    bag = _numbers_bag(tmp_path / "bag", 3, Storage.MCAP)
    path = bag / "metadata.yaml"
    doc = yaml.safe_load(path.read_text())
    edit(doc["rosbag2_bagfile_information"])
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(BagError, match=r"^cannot read bag .*") as err:
        BagReader(bag)
    assert expected in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("text", "expected"),
    [("", "metadata.yaml is empty"), ("- 1\n- 2\n", "no 'rosbag2_bagfile_information'")],
)
def test_empty_or_foreign_metadata(tmp_path, text, expected):
    bag = _numbers_bag(tmp_path / "bag", 3, Storage.MCAP)
    (bag / "metadata.yaml").write_text(text)
    with pytest.raises(BagError, match=expected):
        BagReader(bag)


def test_unparseable_qos_is_a_warning_not_an_error(tmp_path):
    bag = _numbers_bag(tmp_path / "bag", 3, Storage.MCAP)
    path = bag / "metadata.yaml"
    doc = yaml.safe_load(path.read_text())
    entry = doc["rosbag2_bagfile_information"]["topics_with_message_count"][0]
    entry["topic_metadata"]["offered_qos_profiles"] = "- history: 3\n  depth: 0\n"  # incomplete
    path.write_text(yaml.safe_dump(doc))
    warnings: list[str] = []
    with BagReader(bag, warn=warnings.append) as reader:
        assert len(list(reader.messages())) == 4
    (line,) = warnings
    assert "topic /numbers" in line and "offered_qos_profiles' does not parse" in line


def test_newer_metadata_version_is_read_with_a_warning(tmp_path):
    bag = _numbers_bag(tmp_path / "bag", 3, Storage.MCAP)
    path = bag / "metadata.yaml"
    path.write_text(path.read_text().replace("version: 9", "version: 10"))
    warnings: list[str] = []
    assert len(_read_all(bag, warn=warnings.append)) == 4
    assert any("version 10 is newer" in w for w in warnings)


# --- truncated mcap files -----------------------------------------------------------

PAYLOAD = 20_000  # bytes per message: 150 messages make about three 1 MiB chunks


def _big_bag(path: Path, compression: Compression, n: int = 150) -> Path:
    with BagWriter(path, Storage.MCAP, compression, typestore=STORE) as writer:
        writer.add_topic("/blob", STRING)
        writer.add_topic("/numbers", UINT32)
        rng = np.random.default_rng(0)
        for i in range(n):
            text = "".join(rng.choice(list("abcdef"), PAYLOAD))  # compresses a little
            writer.write("/blob", T0 + i * MS, _string(f"{i:04d}{text}"))
            writer.write("/numbers", T0 + i * MS + 1, _uint32(i))
    return path


def _stream_reader_count(data: bytes) -> int:
    """Messages the mcap library's streaming reader gets from (possibly cut) bytes."""
    n = 0
    try:
        for record in StreamReader(io.BytesIO(data)).records:
            n += isinstance(record, Message)
    except Exception:  # the library stops with EndOfFile (or similar) at the cut
        pass
    return n


def _chunk_starts(file: Path) -> list[int]:
    with file.open("rb") as f:
        summary = make_reader(f).get_summary()
    return sorted(c.chunk_start_offset for c in summary.chunk_indexes)


@pytest.mark.parametrize("compression", list(Compression))
def test_truncated_mcap_is_refused_in_one_line_and_recovered(tmp_path, compression):
    bag = _big_bag(tmp_path / "bag", compression)
    (file,) = bag.glob("*.mcap")
    full = file.read_bytes()
    originals = [(m.topic, m.data) for m in _read_all(bag)]
    starts = _chunk_starts(file)
    assert len(starts) >= 3
    cuts = [starts[1], starts[2] + 1000, int(len(full) * 0.9), len(full) - 10]
    for cut in cuts:
        cut_bag = tmp_path / f"cut{cut}"
        cut_bag.mkdir()
        (cut_bag / file.name).write_bytes(full[:cut])  # no metadata.yaml: a killed recording
        with pytest.raises(BagError, match=r"is truncated .*bag-recover") as err:
            BagReader(cut_bag, warn=lambda _line: None)
        assert "\n" not in str(err.value)
        recovered = [(m.topic, m.data) for m in _read_all(cut_bag, recover=True, warn=print)]
        assert recovered == originals[: len(recovered)], "a prefix of what was written"
        oracle = _stream_reader_count(full[:cut])
        assert len(recovered) >= oracle
        if cut == starts[1]:  # cut exactly between chunks: exactly the first chunk's
            assert len(recovered) == oracle > 0
        if compression is Compression.NONE and cut == starts[2] + 1000:
            assert len(recovered) > oracle, "whole messages of the cut chunk recovered too"


def test_recover_bag_writes_a_complete_bag(tmp_path):
    bag = _big_bag(tmp_path / "bag", Compression.ZSTD)
    (file,) = bag.glob("*.mcap")
    cut_bag = tmp_path / "cut"
    cut_bag.mkdir()
    (cut_bag / file.name).write_bytes(file.read_bytes()[: int(file.stat().st_size * 0.7)])
    result = recover_bag(cut_bag, tmp_path / "fixed", warn=lambda _line: None)
    assert result.total > 0 and not result.skipped
    (line,) = result.recoveries
    assert "ends mid-record" in line and "complete messages recovered" in line
    fixed = tmp_path / "fixed"
    assert dict(independent_counts(fixed)) == result.written  # the mcap library agrees
    with BagReader(fixed) as reader:  # complete: no recovery needed, definitions kept
        assert reader.info.declared_count == result.total
        assert not reader.type_problems()
        numbers = [reader.decode(m).data for m in reader.messages(["/numbers"])]
    assert numbers == list(range(len(numbers)))
    with pytest.raises(BagError, match="already exists"):
        recover_bag(cut_bag, fixed)


def test_recovery_reads_lz4_chunks_of_the_mcap_library(tmp_path):
    rows = [(0, T0 + i * MS, _string("x" * 5000 + str(i))) for i in range(400)]
    file = write_mcap(
        tmp_path / "lz4.mcap", [("/t", STRING, STRING_DEF, "")], rows,
        compression=CompressionType.LZ4, chunk_size=100_000,
    )  # fmt: skip
    assert len(_read_all(file)) == 400  # complete: rosbags' reader
    data = file.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    got = [m.data for m in _read_all(cut, recover=True, warn=lambda _line: None)]
    assert got == [r[2] for r in rows[: len(got)]]
    assert len(got) >= _stream_reader_count(data[: len(data) // 2]) > 0


@pytest.mark.parametrize("storage", list(Storage))
def test_files_compressed_as_a_whole(tmp_path, storage):
    """``ros2 bag record --compression-mode file``: each storage file zstd-compressed."""
    from backports import zstd

    bag = _numbers_bag(tmp_path / "bag", 40, storage)
    file = next(p for p in bag.iterdir() if p.suffix in (".mcap", ".db3"))
    packed = file.with_name(file.name + ".zstd")
    packed.write_bytes(zstd.compress(file.read_bytes()))
    file.unlink()
    path = bag / "metadata.yaml"
    doc = yaml.safe_load(path.read_text())
    info = doc["rosbag2_bagfile_information"]
    info.update(compression_mode="FILE", compression_format="zstd")
    info["relative_file_paths"] = [packed.name]
    path.write_text(yaml.safe_dump(doc))
    with BagReader(bag) as reader:
        values = [reader.decode(m).data for m in reader.messages(["/numbers"])]
    assert values == list(range(40))
