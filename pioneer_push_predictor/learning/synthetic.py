"""Synthetic data for tests and benchmarks: analytic camera shots of boxes and pushes.

Nothing here is used by the method itself. :func:`box_shot` makes the
:class:`~pioneer_push_predictor.features.SurfaceFeatures` a perfect depth camera would give
of a box (features on the faces it sees, normals outward, ``r ≈ 0`` inside faces and
larger within ``edge_band`` of an edge, principal direction across the edge).
:func:`carry_push` is a known push rule: the object moves rigidly with the robot, after the
robot closed an initial ``gap``, plus a friction-dependent turn for off-centre contacts.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.geometry import (
    compose,
    inverse,
    make_pose,
    matrix_to_quat,
    pose_from_se2,
    pose_to_se2,
    quat_from_yaw,
    quat_rotate,
    transform_points,
)
from pioneer_push_predictor.geometry.se3 import FloatArray, as_float
from pioneer_push_predictor.rng import RngLike, as_generator
from pioneer_push_predictor.robot import (
    LINK_Z_CENTRE,
    Link,
    base_pose_from_link,
    link_pose_from_base,
)

if TYPE_CHECKING:
    from pioneer_push_predictor.learning.model import PushModel
    from pioneer_push_predictor.learning.motion import Action, TrainingPush

#: Curvature descriptor on an edge (descriptor units) and the band it decays over (m).
EDGE_CURVATURE = 0.3
EDGE_BAND = 0.015
FACE_CURVATURE_NOISE = 0.003

# Unit outward normals of a box's faces (object frame) and two in-face axes each.
_FACES = (
    (np.array([1.0, 0, 0]), 1, 2),
    (np.array([-1.0, 0, 0]), 1, 2),
    (np.array([0, 1.0, 0]), 0, 2),
    (np.array([0, -1.0, 0]), 0, 2),
    (np.array([0, 0, 1.0]), 0, 1),
)


def box_shot(
    size: ArrayLike,
    object_pose: ArrayLike,
    camera_position: ArrayLike,
    spacing: float = 0.01,
    rng: RngLike = None,
    noise: float = 0.0,
) -> SurfaceFeatures:
    """Features of a box of ``size`` ``(3,)`` at ``object_pose`` (world, centre) seen from
    ``camera_position`` (world): every face turned towards the camera (the bottom never),
    sampled on a grid of ``spacing`` (m), positions jittered by ``noise`` (m).

    ``object_pose`` of the result is the centroid of the points with the box's orientation.
    """
    gen = as_generator(rng)
    size = np.asarray(size, dtype=np.float64)
    object_pose = as_float(object_pose, 7, "object pose")
    half = 0.5 * size
    cam_local = transform_points(inverse(object_pose), np.asarray(camera_position, float))
    poses, curv = [], []
    for normal, a, b in _FACES:
        axis = int(np.argmax(np.abs(normal)))
        centre = normal * half
        if np.dot(cam_local - centre, normal) <= 0.0:
            continue
        na = max(2, round(size[a] / spacing))
        nb = max(2, round(size[b] / spacing))
        ga = (np.arange(na) + 0.5) / na * size[a] - half[a]
        gb = (np.arange(nb) + 0.5) / nb * size[b] - half[b]
        A, B = np.meshgrid(ga, gb, indexing="ij")
        pts = np.zeros((A.size, 3))
        pts[:, axis] = centre[axis]
        pts[:, a] = A.ravel()
        pts[:, b] = B.ravel()
        da = half[a] - np.abs(pts[:, a])
        db = half[b] - np.abs(pts[:, b])
        d_edge = np.minimum(da, db)
        r1 = EDGE_CURVATURE * np.clip(1.0 - d_edge / EDGE_BAND, 0.0, 1.0)
        r1 += np.abs(gen.normal(scale=FACE_CURVATURE_NOISE, size=len(pts)))
        r2 = np.minimum(r1, np.abs(gen.normal(scale=FACE_CURVATURE_NOISE, size=len(pts))))
        # Principal direction across the nearest edge; random in the plane inside the face.
        ex = np.zeros((len(pts), 3))
        across_a = da < db
        ex[across_a, a] = 1.0
        ex[~across_a, b] = 1.0
        inside = d_edge > EDGE_BAND
        angle = gen.uniform(0, 2 * np.pi, size=int(inside.sum()))
        ex[inside] = 0.0
        ex[inside, a] = np.cos(angle)
        ex[inside, b] = np.sin(angle)
        ez = np.broadcast_to(normal, ex.shape)
        ey = np.cross(ez, ex)
        q = matrix_to_quat(np.stack([ex, ey, ez], axis=-1))
        poses.append(np.concatenate([pts, q], axis=-1))
        curv.append(np.stack([r1, r2], axis=-1))
    local = np.concatenate(poses)
    world = compose(object_pose, local)
    if noise > 0.0:
        world[:, :3] += gen.normal(scale=noise, size=(len(world), 3))
    points = world[:, :3].copy()
    estimate = make_pose(points.mean(axis=0), object_pose[3:])
    return SurfaceFeatures(world, np.concatenate(curv), estimate, points)


def face_contact_link_pose(
    size: ArrayLike,
    object_pose: ArrayLike,
    face: int,
    link: Link | str,
    offset: float = 0.0,
) -> FloatArray:
    """Link pose (world) in full contact with vertical face ``face`` of an upright box.

    Faces: 0 = +x, 1 = −x, 2 = +y, 3 = −y of the box. ``offset``: lateral shift (m) along
    the face. The link stands at ``LINK_Z_CENTRE``, its x axis into the face.
    """
    size = np.asarray(size, dtype=np.float64)
    object_pose = as_float(object_pose, 7, "object pose")
    normal, a, _ = _FACES[face]
    yaw_normal = np.arctan2(normal[1], normal[0])
    half = 0.5 * size
    local = normal * half
    lateral = np.zeros(3)
    lateral[a] = offset
    centre = transform_points(object_pose, local + lateral)
    yaw = pose_to_se2(object_pose)[2] + yaw_normal + np.pi
    return make_pose([centre[0], centre[1], LINK_Z_CENTRE], quat_from_yaw(yaw))


class SyntheticRule(NamedTuple):
    """The known push rule of :func:`carry_push` (m, rad per unit friction)."""

    gap: float = 0.02
    turn_per_offset: float = 1.5


def robot_motion(base_pose: ArrayLike, vx: float, wz: float, duration: float) -> FloatArray:
    """Final base pose (world) after holding ``(vx, wz)`` for ``duration`` s (unicycle)."""
    x, y, yaw = pose_to_se2(as_float(base_pose, 7, "base pose"))
    if abs(wz) < 1e-9:
        dx, dy, dth = vx * duration, 0.0, 0.0
    else:
        dth = wz * duration
        radius = vx / wz
        dx, dy = radius * np.sin(dth), radius * (1.0 - np.cos(dth))
    c, s = np.cos(yaw), np.sin(yaw)
    return pose_from_se2([x + c * dx - s * dy, y + s * dx + c * dy, yaw + dth])


def carry_push(
    link_pose: ArrayLike,
    link: Link | str,
    object_pose: ArrayLike,
    vx: float,
    wz: float,
    duration: float,
    friction: float,
    rule: SyntheticRule = SyntheticRule(),  # noqa: B008 - immutable NamedTuple
) -> FloatArray:
    """Final object pose under the synthetic rule.

    The robot first closes ``gap`` (the object does not move), then the object rides
    rigidly on the link for the rest of the motion; finally it turns about its centre by
    ``turn_per_offset · offset · (friction − 0.25)`` where ``offset`` is the lateral offset
    (m) of the link centre from the object centre, in the link frame.
    """
    object_pose = as_float(object_pose, 7, "object pose")
    base = base_pose_from_link(link_pose, link)
    closing = rule.gap / max(abs(vx), 1e-9)
    t_push = max(duration - closing, 0.0)
    start = (
        robot_motion(base, vx, 0.0, closing) if wz == 0.0 else robot_motion(base, vx, wz, closing)
    )
    end = robot_motion(start, vx, wz, t_push)
    carried = compose(compose(end, inverse(start)), object_pose)
    link_start = link_pose_from_base(start, link)
    offset = transform_points(inverse(link_start), object_pose[:3])[1]
    turn = rule.turn_per_offset * offset * (friction - 0.25)
    spin = make_pose([0.0, 0.0, 0.0], quat_from_yaw(turn))
    out = compose(carried, spin)
    out[3:] *= np.sign(out[6]) if out[6] != 0 else 1.0
    return out


def quat_yaw_only(q: ArrayLike) -> FloatArray:
    """Helper for tests: rotate +x by ``q`` and return its heading's quaternion."""
    x = quat_rotate(q, np.array([1.0, 0.0, 0.0]))
    return quat_from_yaw(np.arctan2(x[..., 1], x[..., 0]))


#: Camera position used by the synthetic shots (world; the robot looks from the origin).
SYNTHETIC_CAMERA = np.array([0.0, 0.0, 0.85])
#: The training cube of the paper (m) and the pose of its synthetic shot.
CUBE_SIZE = np.array([0.2, 0.2, 0.2])


def synthetic_cube_shot(
    rng: RngLike = 0, size: ArrayLike = CUBE_SIZE, yaw: float = 0.4
) -> tuple[SurfaceFeatures, FloatArray]:
    """The training object's shot: a box ``size`` 1 m ahead of the camera, turned ``yaw``."""
    size = np.asarray(size, dtype=np.float64)
    pose = make_pose([1.0, 0.0, 0.5 * size[2]], quat_from_yaw(yaw))
    return box_shot(size, pose, SYNTHETIC_CAMERA, rng=rng), pose


def synthetic_training_set(
    contacts_per_link: int = 20,
    repeats: int = 2,
    actions: dict[Link, Sequence[Action]] | None = None,
    rule: SyntheticRule = SyntheticRule(),  # noqa: B008 - immutable NamedTuple
    friction_range: tuple[float, float] = (0.15, 0.35),
    seed: int = 0,
) -> tuple[PushModel, list[TrainingPush], SurfaceFeatures, FloatArray]:
    """A model trained on the synthetic cube with pushes following ``rule``.

    Returns ``(model, pushes, cube_features, cube_pose)``. Contacts come from the query
    density on the cube itself (as the paper's training set), ``repeats`` rollouts per
    (contact, action) with friction uniform in ``friction_range``.
    """
    from pioneer_push_predictor.learning.contact import learn_robot_contact_model
    from pioneer_push_predictor.learning.model import ModelSettings, train_model
    from pioneer_push_predictor.learning.motion import (
        STRAIGHT,
        TURN_LEFT,
        TURN_RIGHT,
        TrainingPush,
    )
    from pioneer_push_predictor.learning.query import build_query_density

    gen = as_generator(seed)
    actions = actions or {
        Link.FRONT: (STRAIGHT, TURN_LEFT, TURN_RIGHT),
        Link.SIDE: (STRAIGHT, TURN_LEFT),
    }
    features, pose = synthetic_cube_shot(gen)
    # The face the camera sees best: the one facing the camera (−x of the box frame, yaw 0.4).
    link_poses = {lk: face_contact_link_pose(CUBE_SIZE, pose, 1, lk) for lk in actions}
    settings = ModelSettings()
    pushes = []
    for link, link_actions in actions.items():
        cm = learn_robot_contact_model(features, link_poses[link], link, settings.contact)
        qd = build_query_density(cm, features, settings.query, gen)
        contacts = qd.sample(contacts_per_link, gen).link_poses
        for lp in contacts:
            for action in link_actions:
                for _ in range(repeats):
                    mu = float(gen.uniform(*friction_range))
                    end = carry_push(lp, link, pose, *action, mu, rule)
                    pushes.append(TrainingPush(link, lp, action, mu, pose, end, features))
    model: PushModel = train_model(features, link_poses, pushes, settings, seed=seed)
    return model, pushes, features, pose
