"""One camera shot of an object in the MuJoCo world, and full-contact link poses on it.

A :class:`Shot` is what the robot knows (the object's features from one depth image) next
to what only the simulator knows (the object's true pose). Poses ``(7,)`` are
``[x, y, z, qx, qy, qz, qw]`` in the world (= ``odom``) frame, metres.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pioneer_push_predictor import robot
from pioneer_push_predictor.experiments.errors import ExperimentError
from pioneer_push_predictor.features import SurfaceFeatures, extract_features
from pioneer_push_predictor.features.errors import FeaturesError
from pioneer_push_predictor.geometry import make_pose, quat_from_yaw, yaw_from_quat
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.rng import RngLike, as_generator
from pioneer_push_predictor.sim import World, contact_faces, robot_pose_for_contact, viewing_pose
from pioneer_push_predictor.sim.hidden import WorldKind

#: Friction while a shot is taken (nothing moves; any value works).
SHOT_FRICTION = 0.25


@dataclass(frozen=True)
class Shot:
    """One depth shot: ``features`` (world frame), the object's true pose at the shot, the
    camera's and the robot's poses when it was taken."""

    features: SurfaceFeatures
    object_pose: FloatArray
    camera_pose: FloatArray
    robot_pose: FloatArray


def object_pose_on_ground(world: World, x: float, y: float, yaw: float) -> FloatArray:
    """``(7,)`` upright pose of the world's object resting on the ground at ``(x, y, yaw)``."""
    return make_pose([x, y, world.spec.rest_height], quat_from_yaw(yaw))


def take_shot(world: World, object_pose: FloatArray, heading: float, rng: RngLike = None) -> Shot:
    """Place the object at ``object_pose`` and the robot facing it along world ``heading``
    (rad) at the viewing distance, take one depth shot and extract the features.

    In the perturbed world the camera's mount (height, pitch) and the viewing distance are
    drawn first (the world's view ranges), and the world keeps that mount."""
    gen = as_generator(rng)
    if world.kind is WorldKind.PERTURBED and world.physics.random_views:
        world.mount, distance = world.physics.views.sample(gen)
        robot_pose = viewing_pose(object_pose, heading, distance, world.mount)
    else:
        robot_pose = viewing_pose(object_pose, heading)
    world.place(robot_pose, object_pose, SHOT_FRICTION)
    true_pose = world.object_pose()
    cloud = world.depth_cloud(gen)
    camera = world.camera_pose()
    try:
        features = extract_features(cloud, camera, rng=gen)
    except FeaturesError as err:
        msg = f"no features from the shot of {world.spec.name!r}: {err}"
        raise ExperimentError(msg) from err
    return Shot(features, true_pose, camera, robot_pose)


def full_contact_link_pose(world: World, shot: Shot, link: robot.Link) -> FloatArray:
    """``(7,)`` world pose of ``link`` in full contact with the face of the shot's object
    that faces the camera most (paper §V-A: the link in full contact with one face)."""
    faces = contact_faces(world.spec)
    yaw = float(yaw_from_quat(shot.object_pose[3:]))
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.array([[c, -s], [s, c]])
    to_camera = shot.camera_pose[:2] - shot.object_pose[:2]
    to_camera /= np.linalg.norm(to_camera)
    best = max(faces, key=lambda f: float((rot @ f.normal) @ to_camera))
    base = robot_pose_for_contact(shot.object_pose, best, link)
    return robot.link_pose_from_base(base, link)
