"""``pioneer-push bag-info`` and ``bag-recover`` (pure: no ROS), on bags the tests write:
the JSON shape, declared vs read counts, types that cannot be decoded, the damaged-bag
catalogue (one line, exit code 1, no traceback each)."""

from __future__ import annotations

import json
import shutil

import pytest
from damaged_bags import CATALOGUE, good_bag

from pioneer_push_predictor.bags import Storage
from pioneer_push_predictor.cli import main

TOPIC_KEYS = {"name", "type", "declared", "read", "qos"}
QOS_KEYS = {
    "history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
    "liveliness_lease_duration", "avoid_ros_namespace_conventions",
}  # fmt: skip


def test_json_has_the_documented_shape(tmp_path, capsys):
    bag = good_bag(tmp_path / "bag")
    assert main(["bag-info", str(bag), "--json"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    summary = json.loads(out)
    assert set(summary) == {"storage", "duration", "topics"}
    assert summary["storage"] == "mcap"
    assert summary["duration"] == pytest.approx(0.099)  # 100 messages 1 ms apart
    by_name = {t["name"]: t for t in summary["topics"]}
    assert all(set(t) == TOPIC_KEYS for t in summary["topics"])
    assert by_name["/numbers"] == {
        "name": "/numbers",
        "type": "std_msgs/msg/UInt32",
        "declared": 100,
        "read": 100,
        "qos": [],
    }
    assert by_name["/words"]["read"] == 10


def test_qos_profiles_in_json(tmp_path, capsys):
    from pioneer_push_predictor.bags import DEFAULT_QOS, BagWriter

    with BagWriter(tmp_path / "bag") as writer:
        writer.add_topic("/x", "std_msgs/msg/Empty", [DEFAULT_QOS])
    assert main(["bag-info", str(tmp_path / "bag"), "--json"]) == 0
    (topic,) = json.loads(capsys.readouterr().out)["topics"]
    (qos,) = topic["qos"]
    assert set(qos) == QOS_KEYS
    assert qos["reliability"] == "reliable" and qos["depth"] == 1000
    assert qos["deadline"] == 0.0


def test_table_for_a_single_file_bag(tmp_path, capsys):
    bag = good_bag(tmp_path / "bag", storage=Storage.SQLITE3)
    (db3,) = bag.glob("*.db3")
    alone = shutil.copy(db3, tmp_path / "alone.db3")
    assert main(["bag-info", str(alone)]) == 0
    out = capsys.readouterr().out
    assert "storage:   sqlite3 (1 file(s): alone.db3), no metadata.yaml" in out
    assert "messages:  110 read, — declared" in out
    row = next(line for line in out.splitlines() if line.startswith("/numbers"))
    assert row.split()[:4] == ["/numbers", "std_msgs/msg/UInt32", "—", "100"]


@pytest.mark.parametrize("name", list(CATALOGUE))
def test_damaged_bags_give_one_line_and_exit_code_1(tmp_path, capsys, name):
    make, expected = CATALOGUE[name]
    bag = make(tmp_path)
    assert main(["bag-info", str(bag)]) == 1
    _out, err = capsys.readouterr()
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("bag-info: ") and expected in lines[0]
    assert "Traceback" not in err


def test_bag_recover_command(tmp_path, capsys):
    make, _ = CATALOGUE["truncated-mcap-no-metadata"]
    bag = make(tmp_path)
    assert main(["bag-recover", str(bag), str(tmp_path / "fixed"), "--json"]) == 0
    out, err = capsys.readouterr()
    assert "ends mid-record" in err
    summary = json.loads(out.strip().splitlines()[-1])
    numbers = summary["written"]["/numbers"]
    assert 0 < numbers < 3000 and summary["skipped"] == {}
    assert main(["bag-info", str(tmp_path / "fixed"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    by_name = {t["name"]: t for t in info["topics"]}
    assert by_name["/numbers"]["declared"] == by_name["/numbers"]["read"] == numbers
    # --recover reads the damaged bag directly, with the same counts
    assert main(["bag-info", str(bag), "--recover", "--json"]) == 0
    again = {t["name"]: t["read"] for t in json.loads(capsys.readouterr().out)["topics"]}
    assert again == {name: t["read"] for name, t in by_name.items()}


def test_bag_recover_refuses_an_existing_output(tmp_path, capsys):
    bag = good_bag(tmp_path / "bag")
    (tmp_path / "out").mkdir()
    assert main(["bag-recover", str(bag), str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "already exists; not overwriting" in err and len(err.strip().splitlines()) == 1
