"""The Pioneer 3-DX with its bumper: dimensions and the bumper links' frames (pure core).

Shared by the simulator (collision geometry), the learning core (contact models, query
poses → base poses) and the nodes. All lengths in metres, poses ``[x, y, z, qx, qy, qz,
qw]`` (see :mod:`pioneer_push_predictor.geometry`).

Frames
------
``base_link`` is REP 105's: origin on the ground below the midpoint of the drive wheels'
axle (the rotation centre), x forward, z up.

Each bumper link is a thin plate. Its **link frame** has its origin at the centre of the
plate's contact face, **x along the face's outward normal** (pointing away from the robot,
into an object being pushed) and z up. A link "in full contact" with a planar face of an
object therefore has its x axis anti-parallel to that face's outward normal and its origin
on the face.

Bumper geometry (chosen, with reasons)
--------------------------------------
- Front link: a plate across the front, contact face 0.03 m ahead of the body's front
  (ARIA: 0.210 m ahead of the rotation centre), 0.30 m wide — wider than the paper's objects
  (≤ 0.35 m along their longest side only for the large box) so that a face of the training
  cube is in full contact — and spanning z 0.04–0.20 m, so it meets every library object
  (heights 0.12–0.30 m) below its top and above the ground.
- Side links: plates at the two front corners, turned ±45° about z, 0.12 m long. A forward
  push with a side link drives the object diagonally, with the face in full contact (the
  paper's side-link contact). Left and right are mirror images; the learning core uses
  the left one as "side" (the paper: "we only distinguish between front and side link").
"""

from __future__ import annotations

from enum import Enum
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.geometry import compose, inverse, make_pose, quat_from_yaw
from pioneer_push_predictor.geometry.se3 import FloatArray, as_float, transform_points

# ------------------------------------------------------------------ the base (docs/method.md)

#: Body length, width and height (m).
BODY_SIZE = np.array([0.485, 0.381, 0.217])
#: Body extent ahead of / behind the rotation centre (ARIA footprint: 0.210 / 0.301 over
#: 0.511 m, scaled to the 0.485 m body).
BODY_FRONT = 0.200
BODY_REAR = BODY_SIZE[0] - BODY_FRONT
#: Height of the body's underside above the ground (m).
BODY_CLEARANCE = 0.06
MASS = 9.0
WHEEL_RADIUS = 0.0975
WHEEL_WIDTH = 0.05
#: Distance between the drive wheels' mid-planes (m).
TRACK = 0.33
MAX_LINEAR_SPEED = 1.2
#: Acceleration limits of the base's controller (ARIA defaults are of this order).
MAX_LINEAR_ACCEL = 0.3
MAX_ANGULAR_ACCEL = 1.75

# ------------------------------------------------------------------ the bumper

#: Plate thickness (along the link's x) of every bumper link.
LINK_THICKNESS = 0.02
LINK_Z_RANGE = (0.04, 0.20)
LINK_HEIGHT = LINK_Z_RANGE[1] - LINK_Z_RANGE[0]
LINK_Z_CENTRE = 0.5 * (LINK_Z_RANGE[0] + LINK_Z_RANGE[1])
FRONT_LINK_WIDTH = 0.30
SIDE_LINK_WIDTH = 0.12
#: Gap between the body's front and the front link's contact face.
FRONT_LINK_STANDOFF = 0.03
SIDE_LINK_YAW = np.deg2rad(45.0)


class Link(Enum):
    """Bumper links. ``SIDE`` is the left side link; ``SIDE_RIGHT`` its mirror image."""

    FRONT = "front"
    SIDE = "side"
    SIDE_RIGHT = "side_right"


class LinkGeometry(NamedTuple):
    """A bumper link: its frame in ``base_link`` and the plate's size.

    ``base_T_link``: ``(7,)`` pose of the link frame in ``base_link``.
    ``size``: ``(3,)`` plate extent along the link frame's x (thickness), y (width), z.
    The plate occupies ``x ∈ [−thickness, 0]`` in the link frame.
    """

    link: Link
    base_T_link: FloatArray
    size: FloatArray


def _front() -> LinkGeometry:
    x = BODY_FRONT + FRONT_LINK_STANDOFF
    return LinkGeometry(
        Link.FRONT,
        make_pose([x, 0.0, LINK_Z_CENTRE]),
        np.array([LINK_THICKNESS, FRONT_LINK_WIDTH, LINK_HEIGHT]),
    )


#: Centre of the left side link's contact face in ``base_link`` (x, y). Its plane passes
#: 0.02 m outside the body's front corner (0.200, 0.1905) and 0.028 m outside the front
#: link's end, so a face held flat against the side link touches nothing else of the robot
#: (at (0.19, 0.20) the plane went through the body's corner: the body pushed too). The
#: plate runs from (0.247, 0.173) to (0.163, 0.257), just clear of the front link's end.
SIDE_LINK_FACE_XY = (0.205, 0.215)


def _side(sign: float) -> LinkGeometry:
    x, y = SIDE_LINK_FACE_XY
    return LinkGeometry(
        Link.SIDE if sign > 0 else Link.SIDE_RIGHT,
        make_pose([x, sign * y, LINK_Z_CENTRE], quat_from_yaw(sign * SIDE_LINK_YAW)),
        np.array([LINK_THICKNESS, SIDE_LINK_WIDTH, LINK_HEIGHT]),
    )


LINKS: dict[Link, LinkGeometry] = {
    Link.FRONT: _front(),
    Link.SIDE: _side(+1.0),
    Link.SIDE_RIGHT: _side(-1.0),
}


def parse_link(name: str | Link) -> Link:
    """``"front"``/``"side"``/``"side_right"`` → :class:`Link`; ValueError naming the choices."""
    if isinstance(name, Link):
        return name
    try:
        return Link(name)
    except ValueError:
        choices = ", ".join(repr(link.value) for link in Link)
        msg = f"unknown link {name!r}; choose one of {choices}"
        raise ValueError(msg) from None


def bumper_reach_note(top: float) -> str:
    """Why no link can push an object whose top is ``top`` m above the ground: a sentence
    to end a refusal with when the top is below the bumper's lower edge
    (:data:`LINK_Z_RANGE`), else ``""``."""
    if top >= LINK_Z_RANGE[0]:
        return ""
    return (
        f"the object's top ({top:.3f} m) is below the bumper's lower edge "
        f"({LINK_Z_RANGE[0]:.2f} m): no bumper link can touch it"
    )


def link_pose_from_base(base_pose: ArrayLike, link: Link | str) -> FloatArray:
    """World poses of a link ``(..., 7)`` given world poses of ``base_link``."""
    return compose(base_pose, LINKS[parse_link(link)].base_T_link)


def base_pose_from_link(link_pose: ArrayLike, link: Link | str) -> FloatArray:
    """World poses of ``base_link`` that put a link at ``link_pose`` ``(..., 7)``."""
    return compose(link_pose, inverse(LINKS[parse_link(link)].base_T_link))


def distance_to_link_face(points: ArrayLike, link_pose: ArrayLike, link: Link | str) -> FloatArray:
    """Unsigned distance (m) of world points ``(..., 3)`` to a link's contact face.

    The face is the rectangle ``x = 0``, ``|y| ≤ width/2``, ``|z| ≤ height/2`` of the link
    frame posed at ``link_pose`` (world). Used to weight features in contact models.
    """
    geometry = LINKS[parse_link(link)]
    local = transform_points(inverse(link_pose), as_float(points, 3, "points"))
    half = 0.5 * geometry.size
    dy = np.maximum(np.abs(local[..., 1]) - half[1], 0.0)
    dz = np.maximum(np.abs(local[..., 2]) - half[2], 0.0)
    return np.sqrt(local[..., 0] ** 2 + dy**2 + dz**2)
