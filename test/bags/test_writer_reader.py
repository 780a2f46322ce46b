"""Round trips: core writer → rosbags AnyReader, the mcap library's reader, our reader."""

from __future__ import annotations

import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from pioneer_push_predictor.bags import (
    BagError,
    BagReader,
    BagWriter,
    Compression,
    Storage,
    make_typestore,
    read_info,
)

N = 100
UINT32 = "std_msgs/msg/UInt32"
T0_NS = 1_700_000_000_000_000_000  # as written by conftest.write_numbers
STEP_NS = 10_000_000


@pytest.mark.parametrize("compression", list(Compression))
@pytest.mark.parametrize("storage", list(Storage))
def test_round_trip_with_independent_reader(
    tmp_path, storage, compression, typestore, numbers_bag
):
    bag = numbers_bag(tmp_path / "bag", N, storage, compression, typestore)
    with AnyReader([bag], default_typestore=typestore) as reader:
        numbers = [c for c in reader.connections if c.topic == "/numbers"]
        got = [reader.deserialize(raw, c.msgtype).data for c, _t, raw in reader.messages(numbers)]
        assert got == list(range(N))
        assert {c.topic for c in reader.connections} == {"/numbers", "/words"}
        assert all(c.msgdef.data for c in reader.connections), "definitions stored"
    info = read_info(bag)
    assert info.storage == storage.value
    assert info.message_count == N + N // 10
    assert info.topic("/numbers").count == N
    assert info.start_ns == T0_NS


@pytest.mark.parametrize("compression", list(Compression))
def test_mcap_library_reads_every_message(tmp_path, compression, typestore, numbers_bag):
    bag = numbers_bag(tmp_path / "bag", N, Storage.MCAP, compression, typestore)
    (mcap_file,) = bag.glob("*.mcap")
    with mcap_file.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        rows = [
            (channel.topic, schema.name, message.log_time, message.data)
            for schema, channel, message in reader.iter_messages(topics=["/numbers"])
        ]
    assert summary.statistics.message_count == N + N // 10
    assert [t for _topic, _s, t, _d in rows] == [T0_NS + i * STEP_NS for i in range(N)]
    assert {s for _topic, s, _t, _d in rows} == {UINT32}
    values = [typestore.deserialize_cdr(d, UINT32).data for *_x, d in rows]
    assert values == list(range(N))
    schemas = {s.name: s for s in summary.schemas.values()}
    assert schemas[UINT32].encoding == "ros2msg" and b"uint32 data" in schemas[UINT32].data
    channel = next(c for c in summary.channels.values() if c.topic == "/numbers")
    assert channel.message_encoding == "cdr" and "offered_qos_profiles" in channel.metadata


def test_our_reader_filters_offsets_and_decodes(tmp_path, typestore, numbers_bag):
    bag = numbers_bag(tmp_path / "bag", N, typestore=typestore)
    with BagReader(bag) as reader:
        words = list(reader.messages(["/words"]))
        assert [reader.decode(m).data for m in words] == [f"word {i}" for i in range(0, N, 10)]
        late = list(reader.messages(["/numbers"], start_offset_ns=50 * STEP_NS))
        assert [reader.decode(m).data for m in late] == list(range(50, N))
        with pytest.raises(BagError, match="has no topic /nope"):
            list(reader.messages(["/nope"]))


def test_existing_bag_is_not_overwritten(tmp_path, numbers_bag):
    bag = numbers_bag(tmp_path / "bag", 3)
    before = sorted(p.name for p in bag.iterdir())
    with pytest.raises(BagError, match="already exists; not overwriting"):
        BagWriter(bag)
    assert sorted(p.name for p in bag.iterdir()) == before
    assert read_info(bag).message_count == 3 + 1


def test_unknown_type_is_refused_by_the_writer(tmp_path):
    with BagWriter(tmp_path / "bag") as writer, pytest.raises(BagError, match="unknown message"):
        writer.add_topic("/x", "nope_msgs/msg/Nope")


def test_topic_with_two_types_is_refused(tmp_path):
    with BagWriter(tmp_path / "bag") as writer:
        writer.add_topic("/x", UINT32)
        writer.add_topic("/x", UINT32)  # the same again is fine
        with pytest.raises(BagError, match="recorded as std_msgs/msg/UInt32"):
            writer.add_topic("/x", "std_msgs/msg/String")


def test_custom_type_bag_decodes_from_its_stored_definition(tmp_path):
    store = make_typestore()
    text = {"demo_msgs/msg/Reading": "float64 value\nstring unit\n"}
    with BagWriter(tmp_path / "bag", typestore=store, lookup=text.get) as writer:
        writer.add_topic("/reading", "demo_msgs/msg/Reading")
        msg = store.types["demo_msgs/msg/Reading"](value=1.5, unit="m")
        writer.write("/reading", 1, store.serialize_cdr(msg, "demo_msgs/msg/Reading"))
    with BagReader(tmp_path / "bag") as reader:  # a fresh typestore: only the bag knows it
        (m,) = reader.messages()
        assert reader.decode(m).unit == "m"


# --- damaged bags ------------------------------------------------------------------


def test_missing_bag(tmp_path):
    with pytest.raises(BagError, match="no bag at"):
        BagReader(tmp_path / "nothing")


def test_plain_file_is_not_a_bag(tmp_path):
    path = tmp_path / "file.mcap"
    path.write_bytes(b"hello")
    with pytest.raises(BagError, match=r"file\.mcap is not an mcap file"):
        BagReader(path)
    other = tmp_path / "notes.txt"
    other.write_text("hello")
    with pytest.raises(BagError, match=r"is not a bag: give a bag folder, a \.mcap or a \.db3"):
        BagReader(other)


def test_directory_without_metadata_or_storage(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match=r"is not a bag: no metadata\.yaml and no \.mcap or \.db3"):
        BagReader(tmp_path / "empty")


def test_garbage_metadata(tmp_path, numbers_bag):
    bag = numbers_bag(tmp_path / "bag", 3)
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [1, 2\n")
    with pytest.raises(BagError, match=r"cannot read bag .*: metadata.yaml is not valid YAML"):
        BagReader(bag)


@pytest.mark.parametrize("storage", list(Storage))
@pytest.mark.parametrize("keep", [0.5, 0.9])
def test_truncated_storage(tmp_path, storage, keep, numbers_bag):
    bag = numbers_bag(tmp_path / "bag", 2000, storage)
    (data,) = [p for p in bag.iterdir() if p.name != "metadata.yaml"]
    raw = data.read_bytes()
    data.write_bytes(raw[: int(len(raw) * keep)])
    with pytest.raises(BagError, match="cannot read bag"):
        with BagReader(bag) as reader:
            list(reader.messages())


@pytest.mark.parametrize("storage", list(Storage))
def test_overwritten_storage(tmp_path, storage, numbers_bag):
    bag = numbers_bag(tmp_path / "bag", 200, storage)
    (data,) = [p for p in bag.iterdir() if p.name != "metadata.yaml"]
    data.write_bytes(bytes(range(256)) * 64)
    with pytest.raises(BagError, match="cannot read bag"):
        with BagReader(bag) as reader:
            list(reader.messages())


def test_missing_storage_file(tmp_path, numbers_bag):
    bag = numbers_bag(tmp_path / "bag", 3)
    next(bag.glob("*.mcap")).unlink()
    with pytest.raises(BagError, match="missing"):
        BagReader(bag)
