"""Where to put the robot: a link in full contact with a face, or far enough to see.

Used by ``pioneer-push collect`` until the learning core's query density chooses contacts.
Faces are the vertical side faces of an upright object: edges of its footprint outline
that lie on the outline's convex hull (so a flat link can touch them in full contact) and
are at least :data:`MIN_FACE_LENGTH` long; a cylinder has :data:`CYLINDER_FACES` tangent
lines instead.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor import robot
from pioneer_push_predictor.camera import CameraMount
from pioneer_push_predictor.geometry import make_pose, quat_from_yaw, yaw_from_quat
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.sim.errors import SimError
from pioneer_push_predictor.sim.objects import ObjectSpec, ObjectType, convex_hull_edges

#: Footprint edges shorter than this (m) are not faces (e.g. the segments of a rounded edge).
MIN_FACE_LENGTH = 0.04
CYLINDER_FACES = 16


class Face(NamedTuple):
    """A vertical face in the object frame: ``midpoint`` ``(2,)``, outward unit ``normal``
    ``(2,)``, ``length`` (m, 0 for a cylinder's tangent line)."""

    index: int  # type: ignore[assignment]  # the field hides tuple.index, as intended
    midpoint: FloatArray
    normal: FloatArray
    length: float


def contact_faces(spec: ObjectSpec) -> list[Face]:
    """The faces a bumper link can push in full contact (see the module docstring)."""
    if spec.type is ObjectType.CYLINDER:
        angles = np.linspace(0.0, 2.0 * np.pi, CYLINDER_FACES, endpoint=False)
        normals = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
        return [Face(i, spec.radius * n, n, 0.0) for i, n in enumerate(normals)]
    outline = spec.outline()
    faces: list[Face] = []
    for i in convex_hull_edges(outline):
        a, b = outline[i], outline[(i + 1) % len(outline)]
        edge = b - a
        length = float(np.linalg.norm(edge))
        if length < MIN_FACE_LENGTH:
            continue
        normal = np.array([edge[1], -edge[0]]) / length  # right of a CCW edge = outward
        faces.append(Face(len(faces), 0.5 * (a + b), normal, length))
    if not faces:
        msg = f"object {spec.name!r} has no face of at least {MIN_FACE_LENGTH} m"
        raise SimError(msg)
    return faces


def robot_pose_for_contact(
    object_pose: ArrayLike,
    face: Face,
    link: robot.Link | str,
    gap: float = 0.0,
    offset: float = 0.0,
) -> FloatArray:
    """``(7,)`` base pose putting ``link``'s contact face flat on ``face`` of an upright object.

    The link's centre sits ``gap`` m outside the face's midpoint, shifted ``offset`` m along
    the face (towards the face's left seen from outside), the link's x axis against the
    outward normal. ``object_pose``: ``(7,)`` world pose (only x, y, yaw are used).
    """
    pose = np.asarray(object_pose, dtype=np.float64)
    yaw = float(yaw_from_quat(pose[3:]))
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    normal = rot @ face.normal
    tangent = np.array([normal[1], -normal[0]])
    point = pose[:2] + rot @ face.midpoint + gap * normal + offset * tangent
    link_yaw = np.arctan2(-normal[1], -normal[0])
    link_pose = make_pose([point[0], point[1], robot.LINK_Z_CENTRE], quat_from_yaw(link_yaw))
    base = robot.base_pose_from_link(link_pose, link)
    return make_pose([base[0], base[1], 0.0], quat_from_yaw(yaw_from_quat(base[3:])))


def view_distance(mount: CameraMount | None = None, target_height: float = 0.1) -> float:
    """Ground distance (m) from ``base_link`` at which the camera's optical axis meets a
    point ``target_height`` m up straight ahead (the mount's pitch and height, yaw ignored)."""
    mount = mount if mount is not None else CameraMount()
    x, _, z, _, pitch, _ = mount.xyz_rpy
    if pitch <= 0.0 or z <= target_height:
        msg = "the camera must look down from above the target to compute a view distance"
        raise SimError(msg)
    return float((z - target_height) / np.tan(pitch) + x)


def viewing_pose(
    object_pose: ArrayLike,
    heading: float,
    distance: float | None = None,
    mount: CameraMount | None = None,
    target_height: float = 0.1,
) -> FloatArray:
    """``(7,)`` base pose facing the object along world ``heading`` (rad) from ``distance``
    (default :func:`view_distance`), so the camera sees it centred."""
    pose = np.asarray(object_pose, dtype=np.float64)
    dist = view_distance(mount, target_height) if distance is None else distance
    xy = pose[:2] - dist * np.array([np.cos(heading), np.sin(heading)])
    return make_pose([xy[0], xy[1], 0.0], quat_from_yaw(heading))
