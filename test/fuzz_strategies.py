"""Hypothesis strategies for fuzzing the ROS edges: PointCloud2 messages, PredictPush requests.

Half of the generated clouds have a readable layout (random field order, padding, point
and row steps, endianness, NaN/inf/huge values) so that the decoding path is exercised as
much as the refusals; the other half are damaged at random (missing or mistyped fields,
offsets outside the point, steps that do not add up, truncated or extra data, sizes that
overflow). The number of examples per test is ``FUZZ_EXAMPLES`` (environment; default
given by each test) so that ``scripts/fuzz.sh`` can run a long campaign with the same code.
"""

from __future__ import annotations

import math
import os

import numpy as np
from hypothesis import strategies as st


def examples(default: int) -> int:
    """Examples per fuzz test: ``FUZZ_EXAMPLES`` from the environment, else ``default``."""
    return int(os.environ.get("FUZZ_EXAMPLES", default))


UINT32_MAX = 2**32 - 1
DATATYPES = list(range(0, 10))  # 1..8 are the valid PointField datatypes; 0 and 9 are not
DTYPE_CODES = {1: "b", 2: "B", 3: "h", 4: "H", 5: "i", 6: "I", 7: "f", 8: "d"}
SPECIAL_FLOATS = [math.nan, -math.nan, math.inf, -math.inf, 0.0, -0.0, 1e38, -1e38, 3.4e38,
                  1e-45, 5.0, 1.0, 0.5]  # fmt: skip
FIELD_NAMES = ["x", "y", "z", "rgb", "intensity", "ring", "qx", "qy", "qz", "qw", "r1", "r2",
               "X", " x", "x\x00", "", "ü"]  # fmt: skip
XYZ = ("x", "y", "z")
FEATURE_FIELDS = ("x", "y", "z", "qx", "qy", "qz", "qw", "r1", "r2")

uint32 = st.one_of(st.integers(0, 64), st.integers(0, UINT32_MAX), st.just(UINT32_MAX))


@st.composite
def readable_layout(draw, names=XYZ):
    """Fields ``names`` as float32 count 1 at random (non-overlapping) offsets, plus extras."""
    extra = draw(st.lists(st.sampled_from(["rgb", "intensity", "ring", "pad"]), max_size=3,
                          unique=True))  # fmt: skip
    order = draw(st.permutations(list(names) + extra))
    gaps = draw(st.lists(st.integers(0, 6), min_size=len(order), max_size=len(order)))
    fields, offset = [], 0
    for name, gap in zip(order, gaps, strict=True):
        offset += gap
        datatype = 7 if name in names else draw(st.sampled_from([2, 4, 6, 7]))
        size = np.dtype(DTYPE_CODES[datatype]).itemsize
        fields.append((name, offset, datatype, 1))
        offset += size
    point_step = offset + draw(st.integers(0, 8))
    return fields, point_step


@st.composite
def random_layout(draw, names=XYZ):
    """Any fields: often the wanted ``names`` with a random offset, datatype and count."""
    wanted = list(names) if draw(st.booleans()) else []
    n = draw(st.integers(0, 4))
    chosen = wanted + [draw(st.sampled_from(FIELD_NAMES)) for _ in range(n)]
    small = st.integers(0, 40)
    fields = [
        (
            name,
            draw(st.one_of(small, uint32)),
            draw(st.sampled_from(DATATYPES + [7] * 8)),
            draw(st.one_of(st.just(1), st.integers(0, 3), uint32)),
        )
        for name in chosen
    ]
    return fields, draw(st.one_of(small, uint32))


def _pack(fields, point_step, height, width, row_step, bigendian, values) -> bytearray:
    """Bytes of a cloud whose fields hold ``values`` (cycled; clipped for integer fields)."""
    data = np.zeros(row_step * height, dtype=np.uint8)
    points = np.arange(height)[:, None] * row_step + np.arange(width)[None, :] * point_step
    points = points.reshape(-1)
    order = ">" if bigendian else "<"
    cycled = np.resize(np.asarray(values, dtype=np.float64), len(points) * max(1, len(fields)))
    if not len(points):
        return bytearray(data.tobytes())
    for k, (_, offset, datatype, count) in enumerate(fields):
        code = DTYPE_CODES.get(datatype)
        if code is None or count != 1 or not len(points):
            continue
        dtype = np.dtype(code).newbyteorder(order)
        v = cycled[k * len(points) : (k + 1) * len(points)]
        if dtype.kind in "iu":
            info = np.iinfo(dtype)
            v = np.clip(np.nan_to_num(v, nan=0.0), info.min, info.max)
        with np.errstate(over="ignore", invalid="ignore"):
            raw = v.astype(dtype).view(np.uint8).reshape(len(points), dtype.itemsize)
        index = points[:, None] + offset + np.arange(dtype.itemsize)[None, :]
        inside = (index < len(data)).all(axis=1)
        data[index[inside]] = raw[inside]
    return bytearray(data.tobytes())


def _values(seed: int, n: int) -> np.ndarray:
    """``n`` float64 values for the fields: ordinary numbers mixed with NaN, ±inf, ±0,
    values at the float32 limits and tiny ones (numpy draws them: a few hypothesis draws per
    message keep a thousand messages within seconds)."""
    rng = np.random.default_rng(seed)
    ordinary = rng.normal(0.0, rng.choice([0.01, 1.0, 1e6]), n)
    special = rng.choice(np.array(SPECIAL_FLOATS), n)
    return np.where(rng.random(n) < rng.choice([0.0, 0.05, 0.5]), special, ordinary)


@st.composite
def pointcloud2(draw, names=XYZ, frame_id="camera_depth_optical_frame", max_side=8):
    """A ``sensor_msgs/PointCloud2``: readable (half of the time) or damaged at random."""
    from builtin_interfaces.msg import Time
    from sensor_msgs.msg import PointCloud2, PointField
    from std_msgs.msg import Header

    readable = draw(st.booleans())
    fields, point_step = draw(readable_layout(names) if readable else random_layout(names))
    sides = st.integers(1, max_side) if readable else st.one_of(st.integers(0, 4), uint32)
    height, width = draw(sides), draw(sides)
    row_pad = draw(st.integers(0, 12))
    consistent_rows = readable or draw(st.booleans())
    row_step = point_step * width + row_pad if consistent_rows else draw(uint32)
    if row_step > UINT32_MAX:
        row_step = draw(uint32)
    bigendian = draw(st.booleans())
    seed = draw(st.integers(0, 2**32 - 1))
    size = row_step * height
    if size <= 64 * 1024 and max(height, width, height * width) <= 4096:
        values = _values(seed, max(1, height * width * len(fields)))
        data = _pack(fields, point_step, height, width, row_step, bigendian, values)
    else:  # a header that promises more than any message here carries
        data = bytearray(np.random.default_rng(seed).bytes(seed % 257))
    damage = draw(st.sampled_from(["none"] * 6 + ["truncate", "extend", "empty", "garbage"]))
    rng = np.random.default_rng(seed + 1)
    if damage == "truncate" and data:
        data = data[: int(rng.integers(0, len(data)))]
    elif damage == "extend":
        data += rng.bytes(int(rng.integers(1, 64)))
    elif damage == "empty":
        data = bytearray()
    elif damage == "garbage":
        data = bytearray(rng.bytes(int(rng.integers(0, 512))))
    frame = draw(st.sampled_from([frame_id] * 6 + ["", "map", "base_link", frame_id + " "]))
    stamp = Time(sec=draw(st.integers(0, 10)), nanosec=draw(st.integers(0, 999_999_999)))
    return PointCloud2(
        header=Header(frame_id=frame, stamp=stamp),
        height=height,
        width=width,
        fields=[PointField(name=n, offset=o, datatype=d, count=c) for n, o, d, c in fields],
        is_bigendian=bigendian,
        point_step=point_step,
        row_step=row_step,
        data=bytes(data),
        is_dense=draw(st.booleans()),
    )


# ---------------------------------------------------------------------- PredictPush requests

request_floats = st.one_of(
    st.sampled_from(
        [
            0.0,
            -0.0,
            0.1,
            -0.1,
            0.05,
            1.2,
            1.21,
            10.0,
            math.radians(10.0),
            math.nan,
            math.inf,
            -math.inf,
            1e308,
            -1.7976931348623157e308,
            1e200,
            -1e-300,
            5e-324,
            1e-200,
        ]
    ),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-2.0, max_value=2.0),
)
LINKS = ["", "front", "side", "FRONT", " side ", "Side", "side_right", "left", "bumper",
         "front\x00", "ſide", "\u200bfront"]  # fmt: skip


@st.composite
def predict_push_request(draw):
    """A ``PredictPush.Request``: each part (link, action, duration, counts, link pose
    position, orientation) plausible or nonsense independently, so that one bad part meets
    otherwise good requests."""
    from pioneer_push_predictor_interfaces.srv import PredictPush

    from pioneer_push_predictor.robot import LINK_Z_CENTRE

    def plausible() -> bool:
        return draw(st.integers(0, 3)) > 0  # 3 in 4

    request = PredictPush.Request()
    request.link = draw(st.sampled_from(["", "front", "side"]) if plausible()
                        else st.one_of(st.sampled_from(LINKS), st.text(max_size=12)))  # fmt: skip
    a = request.action
    if plausible():
        a.linear.x = draw(st.sampled_from([0.1, 0.05, 0.2, 1.0]))
        a.angular.z = draw(st.sampled_from([0.0, math.radians(10.0), -math.radians(10.0)]))
    else:
        a.linear.x, a.linear.y, a.linear.z = (draw(request_floats) for _ in range(3))
        a.angular.x, a.angular.y, a.angular.z = (draw(request_floats) for _ in range(3))
    request.duration = draw(st.sampled_from([4.0, 1.0, 0.5, 30.0]) if plausible()
                            else request_floats)  # fmt: skip
    request.num_env_contacts = draw(st.sampled_from([0, 3, 5]) if plausible() else uint32)
    request.num_predictions = draw(st.sampled_from([0, 1, 10, 100]) if plausible() else uint32)
    request.use_link_pose = draw(st.booleans())
    p, q = request.link_pose.position, request.link_pose.orientation
    if plausible():  # at the bumper's height
        p.x, p.y, p.z = draw(st.floats(-3, 3)), draw(st.floats(-3, 3)), LINK_Z_CENTRE
    else:
        p.x, p.y, p.z = (draw(request_floats) for _ in range(3))
    if plausible():  # rotated about z only
        yaw = draw(st.floats(-math.pi, math.pi))
        q.z, q.w = math.sin(yaw / 2), math.cos(yaw / 2)
    else:
        q.x, q.y, q.z, q.w = (draw(request_floats) for _ in range(4))
    return request
