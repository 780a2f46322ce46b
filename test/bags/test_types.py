"""The typestore knows the Jazzy types, our interfaces, and types found by lookup."""

from __future__ import annotations

import pytest

from pioneer_push_predictor.bags import (
    BagError,
    ensure_type,
    make_typestore,
    message_definition,
    service_types,
)

PKG = "pioneer_push_predictor_interfaces"


def test_typestore_has_standard_and_our_service_types():
    store = make_typestore()
    for name in ("std_msgs/msg/UInt32", "sensor_msgs/msg/PointCloud2", "nav_msgs/msg/Odometry"):
        assert name in store.fielddefs
    for part in ("Request", "Response", "Event"):
        assert f"{PKG}/srv/PredictPush_{part}" in store.fielddefs
        assert f"{PKG}/srv/ResetWorld_{part}" in store.fielddefs
    fields = dict(store.fielddefs[f"{PKG}/srv/PredictPush_Request"][1])
    assert {"link", "action", "duration", "num_env_contacts", "use_link_pose"} <= set(fields)


def test_request_round_trips_through_cdr():
    store = make_typestore()
    name = f"{PKG}/srv/ResetWorld_Request"
    cls = store.types[name]
    pose = store.types["geometry_msgs/msg/Pose"]
    point = store.types["geometry_msgs/msg/Point"]
    quat = store.types["geometry_msgs/msg/Quaternion"]
    p = pose(position=point(x=1.0, y=2.0, z=0.0), orientation=quat(x=0.0, y=0.0, z=0.0, w=1.0))
    msg = cls(object="cube", object_pose=p, robot_pose=p, friction=0.25, seed=7, keep_object=True)
    back = store.deserialize_cdr(store.serialize_cdr(msg, name), name)
    assert back.object == "cube" and back.seed == 7 and back.object_pose.position.y == 2.0
    assert back.keep_object is True


def test_service_event_references_request_and_response():
    types = service_types("int32 a\n---\nint32 b\n", "pkg", "Add")
    event = dict(types["pkg/srv/Add_Event"][1])
    assert event["request"][1][0][1] == "pkg/srv/Add_Request"
    assert event["response"][1][0][1] == "pkg/srv/Add_Response"


def test_service_without_separator_is_refused():
    with pytest.raises(BagError, match="no '---' line"):
        service_types("int32 a\n", "pkg", "Broken")


def test_unknown_type_is_found_by_lookup_recursively():
    store = make_typestore()
    texts = {
        "demo_msgs/msg/Outer": "demo_msgs/Inner[] items\nstd_msgs/Header header\n",
        "demo_msgs/msg/Inner": "float64 value\n",
    }
    asked = []

    def lookup(name):
        asked.append(name)
        return texts.get(name)

    ensure_type(store, "demo_msgs/msg/Outer", lookup)
    assert sorted(asked) == ["demo_msgs/msg/Inner", "demo_msgs/msg/Outer"]
    text, rihs = message_definition(store, "demo_msgs/msg/Outer")
    assert "MSG: demo_msgs/Inner" in text and rihs.startswith("RIHS01_")


def test_unknown_type_without_lookup_is_a_clear_error():
    with pytest.raises(BagError, match="unknown message type 'nope_msgs/msg/Nope'"):
        ensure_type(make_typestore(), "nope_msgs/msg/Nope")
