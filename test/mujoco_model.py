"""A small push model trained in the MuJoCo world, for tests that need a real model.

Not the shipped model (that one comes from ``pioneer-push train`` on many more pushes): a
few dozen pushes of the training cube, enough for the chain to give sensible answers.
One camera shot of the cube → features → contacts sampled from each link's query density
→ pushes with friction sampled uniformly → :func:`train_model`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pioneer_push_predictor.features import extract_features
from pioneer_push_predictor.geometry import make_pose, pose_to_se2, quat_from_yaw
from pioneer_push_predictor.learning import (
    STRAIGHT,
    TURN_LEFT,
    TURN_RIGHT,
    Action,
    ModelSettings,
    PushModel,
    TrainingPush,
    build_query_density,
    learn_robot_contact_model,
    train_model,
)
from pioneer_push_predictor.robot import Link, base_pose_from_link, link_pose_from_base
from pioneer_push_predictor.sim import World, contact_faces, robot_pose_for_contact, viewing_pose
from pioneer_push_predictor.sim.world import PENETRATION_TOL

#: The cube's pose in the training shot (odom) and the camera's heading.
CUBE_POSE = make_pose([1.2, 0.0, 0.1], quat_from_yaw(0.3))
ACTIONS: tuple[Action, ...] = (STRAIGHT, TURN_LEFT, TURN_RIGHT)


def _planar(base_pose: np.ndarray) -> np.ndarray:
    x, y, yaw = pose_to_se2(base_pose)
    return make_pose([x, y, 0.0], quat_from_yaw(yaw))


def train_small_model(
    contacts_per_link: int = 8,
    actions: Sequence[Action] = ACTIONS,
    links: Sequence[Link] = (Link.FRONT, Link.SIDE),
    seed: int = 0,
) -> PushModel:
    """A model of ``len(links) × contacts_per_link × len(actions)`` simulated pushes."""
    gen = np.random.default_rng(seed)
    world = World.from_object("training_cube")
    cube = CUBE_POSE.copy()
    cube[2] = world.spec.rest_height
    world.place(viewing_pose(cube, heading=0.0), cube, world.friction)
    features = extract_features(world.depth_cloud(gen), world.camera_pose(), rng=gen)
    # The face turned most towards the camera (heading 0: the one whose normal is most -x).
    yaw = pose_to_se2(cube)[2]
    faces = contact_faces(world.spec)
    face = min(faces, key=lambda f: np.cos(yaw) * f.normal[0] - np.sin(yaw) * f.normal[1])
    full_contact = {
        link: link_pose_from_base(robot_pose_for_contact(cube, face, link), link) for link in links
    }
    settings = ModelSettings()
    pushes = []
    for link in links:
        cm = learn_robot_contact_model(features, full_contact[link], link, settings.contact)
        query = build_query_density(cm, features, settings.query, gen)
        taken = 0
        for link_pose in query.sample(4 * contacts_per_link, gen).link_poses:
            if taken == contacts_per_link:
                break
            base = _planar(base_pose_from_link(link_pose, link))
            world.place(base, cube, world.friction)
            if world.contacts()[2] > PENETRATION_TOL:
                continue
            taken += 1
            for action in actions:
                result = world.push(base, cube, action[:2], action.duration, rng=gen)
                pushes.append(
                    TrainingPush(
                        link, link_pose_from_base(base, link), action, result.friction, cube,
                        result.object_poses[-1], features,
                    )
                )  # fmt: skip
    info = {"source": "test/mujoco_model.py", "pushes": len(pushes)}
    return train_model(features, full_contact, pushes, settings, seed=seed, info=info)
