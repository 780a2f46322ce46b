"""MJCF for one world: the Pioneer 3-DX with its bumper, the ground, and one object.

Every dimension comes from :mod:`pioneer_push_predictor.robot`. The base is kinematic in
the plane (slide x, slide y, hinge yaw, in that order, world axes) driven by velocity
servos (:data:`LINEAR_KV`, :data:`ANGULAR_KV`): stiff enough that a 0.5 kg object pushed
at μ ≈ 0.35 (≈ 1.7 N) slows the base by < 1 mm/s.

Collisions are **explicit contact pairs only** (every geom has ``contype = conaffinity =
0``): each robot geom with each object piece, and each object piece with the ground. The
pairs carry the friction in force, which :class:`~pioneer_push_predictor.sim.world.World`
sets per rollout (MuJoCo would otherwise take the element-wise maximum of the two geoms'
friction, and an object at the default friction of 1 would override every sampled value).
The robot's geoms are in geom group :data:`ROBOT_GROUP` so the camera's rays skip them.
"""

from __future__ import annotations

from functools import lru_cache
from typing import NamedTuple

import mujoco
import numpy as np

from pioneer_push_predictor import robot
from pioneer_push_predictor.geometry import compose, make_pose, quat_to_wxyz
from pioneer_push_predictor.sim.errors import SimError
from pioneer_push_predictor.sim.objects import ObjectSpec, ObjectType, convex_pieces

#: Physics time step (s).
TIMESTEP = 0.002
#: Velocity-servo gains of the base: slide x/y (N per m/s) and yaw (N·m per rad/s).
LINEAR_KV = 3000.0
ANGULAR_KV = 300.0
#: Geom groups: the object (0), the robot (1, invisible to the camera) and the ground (2,
#: intersected analytically by the camera, which is much faster than MuJoCo's ray-plane test).
SCENE_GROUP = 0
ROBOT_GROUP = 1
GROUND_GROUP = 2
#: Default friction written into the pairs (replaced per rollout).
DEFAULT_FRICTION = 0.25

BASE_JOINTS = ("base_x", "base_y", "base_yaw")
OBJECT_JOINT = "object"
GROUND = "ground"


class RobotGeom(NamedTuple):
    name: str
    xml: str


def _fmt(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.ravel(values))


def robot_geoms() -> list[RobotGeom]:
    """Collision geoms of the Pioneer in ``base_link``: body, wheels, caster, bumper plates."""
    g = f'contype="0" conaffinity="0" group="{ROBOT_GROUP}"'
    body_x = 0.5 * (robot.BODY_FRONT - robot.BODY_REAR)
    body_z = 0.5 * (robot.BODY_CLEARANCE + robot.BODY_SIZE[2])
    body_half = [0.5 * robot.BODY_SIZE[0], 0.5 * robot.BODY_SIZE[1], body_z - robot.BODY_CLEARANCE]
    geoms = [
        RobotGeom(
            "body",
            f'<geom name="body" type="box" pos="{_fmt([body_x, 0, body_z])}" '
            f'size="{_fmt(body_half)}" {g}/>',
        )
    ]
    for side, sign in (("left", 1.0), ("right", -1.0)):
        pos = [0.0, sign * 0.5 * robot.TRACK, robot.WHEEL_RADIUS]
        geoms.append(
            RobotGeom(
                f"wheel_{side}",
                f'<geom name="wheel_{side}" type="cylinder" pos="{_fmt(pos)}" '
                f'size="{_fmt([robot.WHEEL_RADIUS, 0.5 * robot.WHEEL_WIDTH])}" '
                f'euler="1.5707963 0 0" {g}/>',
            )
        )
    caster_r = robot.BODY_CLEARANCE
    geoms.append(
        RobotGeom(
            "caster",
            f'<geom name="caster" type="sphere" '
            f'pos="{_fmt([-robot.BODY_REAR + 0.08, 0, caster_r])}" '
            f'size="{caster_r}" {g}/>',
        )
    )
    for link, geometry in robot.LINKS.items():
        centre = compose(geometry.base_T_link, make_pose([-0.5 * geometry.size[0], 0.0, 0.0]))
        geoms.append(
            RobotGeom(
                f"link_{link.value}",
                f'<geom name="link_{link.value}" type="box" pos="{_fmt(centre[:3])}" '
                f'quat="{_fmt(quat_to_wxyz(centre[3:]))}" size="{_fmt(0.5 * geometry.size)}" '
                f'rgba="0.9 0.6 0.1 1" {g}/>',
            )
        )
    return geoms


def object_geoms(spec: ObjectSpec) -> tuple[list[str], list[str]]:
    """``(asset xml lines, geom xml lines)`` of an object; geoms named ``object_<i>``."""
    g = f'contype="0" conaffinity="0" group="{SCENE_GROUP}"'
    if spec.type is ObjectType.BOX:
        size = _fmt(0.5 * np.asarray(spec.size))
        return [], [f'<geom name="object_0" type="box" size="{size}" mass="{spec.mass}" {g}/>']
    if spec.type is ObjectType.CYLINDER:
        size = _fmt([spec.radius, 0.5 * spec.height])
        return [], [
            f'<geom name="object_0" type="cylinder" size="{size}" mass="{spec.mass}" {g}/>'
        ]
    pieces = convex_pieces(spec.outline())
    areas = np.array([_area(p) for p in pieces])
    assets, geoms = [], []
    half = 0.5 * spec.height
    for i, piece in enumerate(pieces):
        vertices = np.concatenate(
            [np.c_[piece, np.full(len(piece), -half)], np.c_[piece, np.full(len(piece), half)]]
        )
        assets.append(f'<mesh name="piece_{i}" vertex="{_fmt(vertices)}"/>')
        mass = spec.mass * areas[i] / areas.sum()
        geoms.append(
            f'<geom name="object_{i}" type="mesh" mesh="piece_{i}" mass="{mass:.9g}" {g}/>'
        )
    return assets, geoms


def _area(polygon: np.ndarray) -> float:
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * abs(float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)))


def world_xml(spec: ObjectSpec) -> str:
    """The MJCF text of the world for one object."""
    assets, obj = object_geoms(spec)
    rgeoms = robot_geoms()
    n_obj = len(obj)
    # Inertia of the base about z: a uniform box of the body's footprint.
    izz = robot.MASS * (robot.BODY_SIZE[0] ** 2 + robot.BODY_SIZE[1] ** 2) / 12.0
    pairs = []
    friction = _fmt([DEFAULT_FRICTION, DEFAULT_FRICTION, 0.005, 0.0001, 0.0001])
    for i in range(n_obj):
        pairs.append(
            f'<pair geom1="object_{i}" geom2="{GROUND}" condim="3" friction="{friction}"/>'
        )
        for rg in rgeoms:
            pairs.append(
                f'<pair geom1="{rg.name}" geom2="object_{i}" condim="3" friction="{friction}"/>'
            )
    newline = "\n      "
    return f"""<mujoco model="pioneer_push_{spec.name}">
  <compiler angle="radian"/>
  <option timestep="{TIMESTEP}" integrator="implicitfast" cone="elliptic"/>
  <asset>
      {newline.join(assets)}
  </asset>
  <worldbody>
    <geom name="{GROUND}" type="plane" size="0 0 1" contype="0" conaffinity="0"
          group="{GROUND_GROUP}"/>
    <body name="base">
      <joint name="base_x" type="slide" axis="1 0 0"/>
      <joint name="base_y" type="slide" axis="0 1 0"/>
      <joint name="base_yaw" type="hinge" axis="0 0 1"/>
      <inertial pos="0 0 0.15" mass="{robot.MASS}" diaginertia="{izz} {izz} {izz}"/>
      {newline.join(rg.xml for rg in rgeoms)}
    </body>
    <body name="object" pos="0 0 {spec.rest_height}">
      <freejoint name="{OBJECT_JOINT}"/>
      {newline.join(obj)}
    </body>
  </worldbody>
  <actuator>
    <velocity name="v_x" joint="base_x" kv="{LINEAR_KV}"/>
    <velocity name="v_y" joint="base_y" kv="{LINEAR_KV}"/>
    <velocity name="v_yaw" joint="base_yaw" kv="{ANGULAR_KV}"/>
  </actuator>
  <contact>
    {newline.join(pairs)}
  </contact>
</mujoco>
"""


@lru_cache(maxsize=32)
def compiled_model(spec: ObjectSpec) -> mujoco.MjModel:
    """The compiled model for ``spec``, built once per object (callers get copies)."""
    xml = world_xml(spec)
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as err:
        msg = f"object {spec.name!r} ({spec.source}): MuJoCo rejected its model: {err}"
        raise SimError(msg) from err
