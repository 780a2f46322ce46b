"""``sensor_msgs/PointCloud2`` ↔ numpy, zero-copy, with real layout checks.

Decoding views ``msg.data`` through a numpy structured dtype (no copy); the layout is
checked first and every problem raises :class:`CloudLayoutError` saying what was wrong.
The fields read must be float32 with count 1 (what Kinect drivers publish); a big-endian
cloud is decoded too (into a native-order copy).
"""

from __future__ import annotations

import array

import numpy as np
from builtin_interfaces.msg import Time
from sensor_msgs.msg import PointCloud2, PointField
from std_msgs.msg import Header

from pioneer_push_predictor.features import SurfaceFeatures

XYZ = ("x", "y", "z")
#: Fields of ``/surface_features``, float32 each, in this order.
FEATURE_FIELDS = ("x", "y", "z", "qx", "qy", "qz", "qw", "r1", "r2")
_FLOAT32_SIZE = 4
_DATATYPE_NAMES = {
    PointField.INT8: "int8",
    PointField.UINT8: "uint8",
    PointField.INT16: "int16",
    PointField.UINT16: "uint16",
    PointField.INT32: "int32",
    PointField.UINT32: "uint32",
    PointField.FLOAT32: "float32",
    PointField.FLOAT64: "float64",
}


class CloudLayoutError(ValueError):
    """A PointCloud2's layout is not one we can read (says what is wrong)."""


def _fields_dtype(msg: PointCloud2, names: tuple[str, ...]) -> np.dtype:
    """Structured dtype over one point (``itemsize = point_step``) for float32 ``names``."""
    by_name = {f.name: f for f in msg.fields}
    missing = [n for n in names if n not in by_name]
    if missing:
        have = ", ".join(sorted(by_name)) or "none"
        msg_ = f"cloud has no field(s) {', '.join(missing)} (fields: {have})"
        raise CloudLayoutError(msg_)
    offsets = []
    for name in names:
        f = by_name[name]
        if f.datatype != PointField.FLOAT32:
            kind = _DATATYPE_NAMES.get(f.datatype, f"unknown datatype {f.datatype}")
            msg_ = f"field {name!r} is {kind}, need float32"
            raise CloudLayoutError(msg_)
        if f.count != 1:
            msg_ = f"field {name!r} has count {f.count}, need 1"
            raise CloudLayoutError(msg_)
        if f.offset + _FLOAT32_SIZE > msg.point_step:
            msg_ = (
                f"field {name!r} at offset {f.offset} does not fit in point_step {msg.point_step}"
            )
            raise CloudLayoutError(msg_)
        offsets.append(f.offset)
    fmt = ">f4" if msg.is_bigendian else "<f4"
    return np.dtype(
        {"names": list(names), "formats": [fmt] * len(names), "offsets": offsets,
         "itemsize": msg.point_step}
    )  # fmt: skip


def structured_view(msg: PointCloud2, names: tuple[str, ...] = XYZ) -> np.ndarray:
    """``(height, width)`` structured array viewing ``msg.data`` (zero-copy; the fields are
    in the cloud's byte order)."""
    if msg.height == 0 or msg.width == 0:
        msg_ = f"cloud is empty ({msg.height} × {msg.width} points)"
        raise CloudLayoutError(msg_)
    if msg.point_step == 0:
        msg_ = "point_step is 0"
        raise CloudLayoutError(msg_)
    dtype = _fields_dtype(msg, names)
    if msg.row_step < msg.point_step * msg.width:
        msg_ = f"row_step {msg.row_step} < point_step {msg.point_step} × width {msg.width}"
        raise CloudLayoutError(msg_)
    need = msg.row_step * msg.height
    have = len(msg.data)
    if have != need:
        msg_ = (
            f"data has {have} bytes, expected row_step {msg.row_step} × height "
            f"{msg.height} = {need}"
        )
        raise CloudLayoutError(msg_)
    buffer = memoryview(msg.data).cast("B")
    return np.ndarray(
        (msg.height, msg.width), dtype=dtype, buffer=buffer, strides=(msg.row_step, msg.point_step)
    )


def cloud_to_xyz(msg: PointCloud2) -> np.ndarray:
    """``(height, width, 3)`` float32 x/y/z of an organized (or ``height`` 1) cloud.

    Zero-copy (a strided view of ``msg.data``) when x, y, z are consecutive and the cloud is
    little-endian, else a native-order copy of just those fields. NaNs are kept.
    """
    view = structured_view(msg, XYZ)
    fields = view.dtype.fields
    assert fields is not None  # a structured dtype
    ox = fields["x"][1]
    if not msg.is_bigendian and fields["y"][1] == ox + 4 and fields["z"][1] == ox + 8:
        return np.ndarray(
            (msg.height, msg.width, 3),
            dtype="<f4",
            buffer=memoryview(msg.data).cast("B"),
            offset=ox,
            strides=(msg.row_step, msg.point_step, _FLOAT32_SIZE),
        )
    return np.stack([view["x"], view["y"], view["z"]], axis=-1).astype(np.float32)


def xyz_to_cloud(
    points: np.ndarray, frame_id: str, stamp: Time, dense: bool | None = None
) -> PointCloud2:
    """A Kinect-style cloud: ``(H, W, 3)`` or ``(N, 3)`` → float32 x/y/z, point_step 16.

    ``dense`` is ``is_dense``; None: true iff every point is finite. Kinect drivers (and the
    fake driver) always say false, NaN or not.
    """
    pts = np.asarray(points, dtype=np.float32)
    if pts.ndim == 2:
        pts = pts[None]
    height, width = pts.shape[:2]
    packed = np.zeros((height, width, 4), dtype="<f4")
    packed[..., :3] = pts
    fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
              for i, n in enumerate(XYZ)]  # fmt: skip
    if dense is None:
        dense = bool(np.isfinite(pts).all())
    return _cloud(packed, fields, 16, frame_id, stamp, dense=dense)


def features_to_cloud(features: SurfaceFeatures, frame_id: str, stamp: Time) -> PointCloud2:
    """``/surface_features``: one point per feature, float32 ``x y z qx qy qz qw r1
    r2``, ``height`` 1."""
    values = np.concatenate([features.poses, features.curvatures], axis=1).astype("<f4")
    fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1)
              for i, n in enumerate(FEATURE_FIELDS)]  # fmt: skip
    return _cloud(values[None], fields, 4 * len(FEATURE_FIELDS), frame_id, stamp, dense=True)


def cloud_to_features(msg: PointCloud2) -> tuple[np.ndarray, np.ndarray]:
    """Decode ``/surface_features``: poses ``(N, 7)`` and curvatures ``(N, 2)``, float64."""
    view = structured_view(msg, FEATURE_FIELDS).reshape(-1)
    values = np.stack([view[n] for n in FEATURE_FIELDS], axis=1).astype(np.float64)
    return values[:, :7], values[:, 7:]


def _cloud(
    values: np.ndarray,
    fields: list[PointField],
    point_step: int,
    frame_id: str,
    stamp: Time,
    dense: bool,
) -> PointCloud2:
    height, width = values.shape[:2]
    data = array.array("B")
    data.frombytes(np.ascontiguousarray(values).tobytes())
    return PointCloud2(
        header=Header(frame_id=frame_id, stamp=stamp),
        height=height,
        width=width,
        fields=fields,
        is_bigendian=False,
        point_step=point_step,
        row_step=point_step * width,
        data=data,
        is_dense=dense,
    )
