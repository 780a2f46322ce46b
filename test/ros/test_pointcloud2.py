"""PointCloud2 ↔ numpy: zero-copy decoding, layout checks with reasons, round trips."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy")
from builtin_interfaces.msg import Time
from sensor_msgs.msg import PointField

from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.geometry import random_poses
from pioneer_push_predictor.ros.pointcloud2 import (
    CloudLayoutError,
    cloud_to_features,
    cloud_to_xyz,
    features_to_cloud,
    structured_view,
    xyz_to_cloud,
)

STAMP = Time(sec=12, nanosec=500)


def _cloud(h=4, w=5, seed=0):
    pts = np.random.default_rng(seed).normal(size=(h, w, 3)).astype(np.float32)
    pts[0, 0] = np.nan
    return pts, xyz_to_cloud(pts, "camera_depth_optical_frame", STAMP)


def test_xyz_round_trip_is_zero_copy():
    pts, msg = _cloud()
    assert msg.point_step == 16 and msg.row_step == 16 * 5 and not msg.is_dense
    xyz = cloud_to_xyz(msg)
    np.testing.assert_array_equal(xyz, pts)
    assert np.shares_memory(xyz, np.frombuffer(memoryview(msg.data), dtype=np.uint8))


def test_row_padding_and_field_order_are_respected():
    pts = np.arange(2 * 3 * 3, dtype=np.float32).reshape(2, 3, 3)
    point_step, row_step = 20, 70
    raw = np.zeros(row_step * 2, dtype=np.uint8)
    offsets = {"z": 0, "x": 8, "y": 12}  # not consecutive: decoded by copying fields
    for r in range(2):
        for c in range(3):
            for k, name in enumerate("xyz"):
                o = r * row_step + c * point_step + offsets[name]
                raw[o : o + 4] = np.frombuffer(pts[r, c, k].tobytes(), np.uint8)
    _, msg = _cloud(2, 3)
    msg.fields = [PointField(name=n, offset=o, datatype=PointField.FLOAT32, count=1)
                  for n, o in offsets.items()]  # fmt: skip
    msg.point_step, msg.row_step = point_step, row_step
    msg.data = raw.tobytes()
    np.testing.assert_array_equal(cloud_to_xyz(msg), pts)


def _set(msg, **kwargs):
    for k, v in kwargs.items():
        setattr(msg, k, v)
    return msg


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda m: _set(m, data=m.data[:-3]), "expected row_step"),
        (lambda m: _set(m, point_step=8), "at offset 8 does not fit in point_step 8"),
        (lambda m: _set(m, point_step=24), r"row_step 80 < point_step 24"),
        (lambda m: _set(m, fields=m.fields[:2]), r"no field\(s\) z"),
        (
            lambda m: [setattr(f, "datatype", PointField.FLOAT64) for f in m.fields] and m,
            "is float64, need float32",
        ),
        (
            lambda m: [setattr(f, "datatype", PointField.UINT16) for f in m.fields] and m,
            "is uint16, need float32",
        ),
        (lambda m: [setattr(f, "count", 2) for f in m.fields] and m, "count 2"),
        (lambda m: _set(m, width=0, row_step=0, data=b""), "empty"),
        (lambda m: _set(m, point_step=0), "point_step is 0"),
    ],
)
def test_bad_layouts_say_what_is_wrong(mutate, match):
    _, msg = _cloud()
    msg = mutate(msg)
    with pytest.raises(CloudLayoutError, match=match):
        cloud_to_xyz(msg)


def test_features_round_trip():
    poses = random_poses(0, (7,))
    curv = np.abs(np.random.default_rng(1).normal(size=(7, 2)))
    curv = np.sort(curv, axis=1)[:, ::-1]
    feats = SurfaceFeatures(poses, curv, poses[0], poses[:, :3])
    msg = features_to_cloud(feats, "odom", STAMP)
    assert [f.name for f in msg.fields] == ["x", "y", "z", "qx", "qy", "qz", "qw", "r1", "r2"]
    assert msg.point_step == 36 and msg.height == 1 and msg.width == 7
    assert msg.header.frame_id == "odom" and msg.header.stamp == STAMP
    got_poses, got_curv = cloud_to_features(msg)
    np.testing.assert_allclose(got_poses, poses, atol=1e-6)
    np.testing.assert_allclose(got_curv, curv, rtol=1e-6)
    assert structured_view(msg, ("r1",)).shape == (1, 7)


def test_big_endian_clouds_are_decoded():
    pts, msg = _cloud(3, 4)
    raw = np.zeros((3, 4, 4), dtype=">f4")
    raw[..., :3] = pts
    msg.is_bigendian = True
    msg.data = raw.tobytes()
    xyz = cloud_to_xyz(msg)
    assert xyz.dtype == np.float32 and xyz.dtype.isnative
    np.testing.assert_array_equal(xyz, pts)
