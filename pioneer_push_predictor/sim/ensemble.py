"""Many rollouts of one push at once: the same shape, different hidden physics.

:class:`PushEnsemble` compiles the world of one object (robot, ground, the object) with a
coarser time step than :class:`~pioneer_push_predictor.sim.world.World` and rolls out one
push for a list of :class:`~pioneer_push_predictor.sim.hidden.HiddenParams` in a single
``mujoco.rollout`` call (C loop, one thread). The base follows the same velocity ramp as
the world's controller, computed up front (the servoed base hardly feels the object, so its
path does not depend on the rollout). Before the push, an object that overlaps the robot
(a reconstructed shape is never exact) is moved out along the pushing link's normal.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout
from numpy.typing import ArrayLike

from pioneer_push_predictor import robot
from pioneer_push_predictor.geometry import (
    make_pose,
    quat_from_wxyz,
    quat_rotate,
    quat_to_wxyz,
    yaw_from_quat,
)
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.sim.errors import SimError, SimulationError
from pioneer_push_predictor.sim.hidden import (
    CONDIM_SLIDING,
    CONDIM_TORSIONAL,
    HiddenParams,
    mark_offset_frame,
)
from pioneer_push_predictor.sim.model import BASE_JOINTS, GROUND, OBJECT_JOINT, world_xml
from pioneer_push_predictor.sim.objects import ObjectSpec
from pioneer_push_predictor.sim.world import CONTROL_DT

#: Default physics step of ensembles (s): 2.5 × the world's; see docs/physics_predictor.md.
ENSEMBLE_TIMESTEP = 0.005
#: An object whose z axis is tilted more than this (rad) from upright has toppled.
TOPPLE_TILT = float(np.deg2rad(30.0))
#: Robot–object overlaps deeper than this (m) at the start are resolved by moving the object.
OVERLAP_TOL = 5e-4
#: Rounds of overlap resolution.
OVERLAP_ROUNDS = 4


@dataclass(frozen=True)
class EnsembleResult:
    """``final_poses`` ``(N, 7)`` world poses of the object frame at the end of each
    rollout; ``start_pose`` ``(7,)`` where the object started (after overlap resolution);
    ``stable`` ``(N,)`` the rollout stayed finite and upright (no toppling)."""

    final_poses: FloatArray
    start_pose: FloatArray
    stable: np.ndarray


def base_controls(twist: ArrayLike, duration: float, yaw0: float, timestep: float) -> FloatArray:
    """``(S, 3)`` world-frame base velocity commands per physics step: the world's ramp
    (:data:`~pioneer_push_predictor.robot.MAX_LINEAR_ACCEL` and angular) towards ``twist``
    ``(vx, wz)`` every :data:`CONTROL_DT`, along the yaw it integrates from ``yaw0``.

    A ``timestep`` that divides :data:`CONTROL_DT` repeats each control step's command; one
    that is a multiple of it (:func:`steps_per_control`) gets the mean of the commands it
    spans, the last step's padded with zero commands after the push's end, so the base
    travels the commanded distance (the mean of world-frame velocities is the mean
    displacement rate).

    The ramp is a scalar recurrence, so it runs on Python floats (the same IEEE doubles as
    NumPy's; 0.8 ms for a 4 s push against 4.5 ms with per-step array calls); the
    headings' sines and cosines are taken in one vectorised call."""
    cmd = np.clip(
        np.asarray(twist, dtype=np.float64), -robot.MAX_LINEAR_SPEED, robot.MAX_LINEAR_SPEED
    )
    n_ctrl = max(1, round(duration / CONTROL_DT))
    n_sub, n_span = steps_per_control(timestep)
    dv, dw = robot.MAX_LINEAR_ACCEL * CONTROL_DT, robot.MAX_ANGULAR_ACCEL * CONTROL_DT
    cmd_v, cmd_w = float(cmd[0]), float(cmd[1])
    v = w = 0.0
    yaw = float(yaw0)
    speeds, turns, yaws = [], [], []
    for _ in range(n_ctrl):
        v += min(max(cmd_v - v, -dv), dv)
        w += min(max(cmd_w - w, -dw), dw)
        speeds.append(v)
        turns.append(w)
        yaws.append(yaw)
        yaw += w * CONTROL_DT
    heading = np.asarray(yaws)
    speed = np.asarray(speeds)
    out = np.column_stack([speed * np.cos(heading), speed * np.sin(heading), turns])
    if n_span > 1:
        padded = np.zeros((-(-n_ctrl // n_span) * n_span, 3))
        padded[:n_ctrl] = out
        return padded.reshape(-1, n_span, 3).mean(axis=1)
    return np.repeat(out, n_sub, axis=0)


def steps_per_control(timestep: float) -> tuple[int, int]:
    """``(physics steps per control step, control steps per physics step)`` of an ensemble
    ``timestep`` (s): one of the two is 1. Raises :class:`SimError` unless ``timestep``
    divides :data:`CONTROL_DT` or is a whole multiple of it."""
    if not (np.isfinite(timestep) and timestep > 0.0):
        msg = f"ensemble time step must be positive, got {timestep}"
        raise SimError(msg)
    n_sub, n_span = round(CONTROL_DT / timestep), round(timestep / CONTROL_DT)
    if n_sub >= 1 and abs(n_sub * timestep - CONTROL_DT) <= 1e-12:
        return n_sub, 1
    if n_span >= 1 and abs(n_span * CONTROL_DT - timestep) <= 1e-12:
        return 1, n_span
    msg = (
        f"ensemble time step {timestep} s must divide the control step {CONTROL_DT} s "
        "or be a whole multiple of it"
    )
    raise SimError(msg)


class PushEnsemble:
    """Rollouts of pushes of one object shape (see the module docstring)."""

    def __init__(self, spec: ObjectSpec, timestep: float = ENSEMBLE_TIMESTEP) -> None:
        steps_per_control(timestep)  # refuses a step the base's commands cannot follow
        try:
            model = mujoco.MjModel.from_xml_string(world_xml(spec))
        except ValueError as err:
            msg = f"the shape {spec.name!r} cannot be simulated: {err}"
            raise SimError(msg) from err
        model.opt.timestep = timestep
        self.spec = spec
        self.timestep = float(timestep)
        self.model = model
        self.data = mujoco.MjData(model)
        m = model
        self._base_qpos = [m.jnt_qposadr[m.joint(j).id] for j in BASE_JOINTS]
        self._obj_qpos = m.jnt_qposadr[m.joint(OBJECT_JOINT).id]
        ground = m.geom(GROUND).id
        self._ground_pairs = np.flatnonzero((m.pair_geom1 == ground) | (m.pair_geom2 == ground))
        self._robot_pairs = np.setdiff1d(np.arange(m.npair), self._ground_pairs)
        self._body = m.body("object").id
        self._mass = float(m.body_mass[self._body])
        self._inertia = m.body_inertia[self._body].copy()
        self._ipos = m.body_ipos[self._body].copy()
        self._frame_flags = (int(m.body_sameframe[self._body]), int(m.body_simple[self._body]))
        first = m.body("object").geomadr[0]
        self._object_geoms = set(range(first, first + m.body("object").geomnum[0]))
        self._ground = ground
        self._spec_state = mujoco.mjtState.mjSTATE_FULLPHYSICS
        self._members: list[mujoco.MjModel] = []
        self._datas: list[mujoco.MjData] = []

    def member_model(
        self, hidden: HiddenParams, into: mujoco.MjModel | None = None
    ) -> mujoco.MjModel:
        """A copy of the model with ``hidden``'s physics (as the world applies it);
        ``into``: a copy made before, overwritten instead (every field a member changes is
        set each time)."""
        m = copy.copy(self.model) if into is None else into
        g, r = self._ground_pairs, self._robot_pairs
        m.pair_friction[g, 0:2] = hidden.ground_friction
        m.pair_friction[r, 0:2] = hidden.bumper_friction
        if hidden.torsion > 0.0:
            m.pair_friction[g, 2] = hidden.torsion
            m.pair_dim[g] = CONDIM_TORSIONAL
        else:
            m.pair_dim[g] = CONDIM_SLIDING
        m.pair_solref[g] = hidden.solref
        m.pair_solimp[g] = hidden.solimp
        m.pair_solref[r] = hidden.bumper_solref
        m.pair_solimp[r] = hidden.bumper_solimp
        mass = self._mass if hidden.mass is None else float(hidden.mass)
        m.body_mass[self._body] = mass
        m.body_inertia[self._body] = self._inertia * (mass / self._mass)
        m.body_ipos[self._body] = self._ipos + np.asarray(hidden.com_offset)
        mark_offset_frame(m, self._body, hidden, self._frame_flags)
        mujoco.mj_setConst(m, self.data)
        return m

    def _place(self, robot_pose: FloatArray, object_pose: FloatArray) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self._base_qpos] = [robot_pose[0], robot_pose[1], yaw_from_quat(robot_pose[3:])]
        d.qpos[self._obj_qpos : self._obj_qpos + 3] = object_pose[:3]
        d.qpos[self._obj_qpos + 3 : self._obj_qpos + 7] = quat_to_wxyz(object_pose[3:])
        mujoco.mj_forward(m, d)

    def _overlap(self) -> float:
        """Deepest robot–object penetration (m, ≥ 0) of the current state."""
        d = self.data
        depth = 0.0
        for i in range(d.ncon):
            g1, g2 = d.contact.geom[i]
            if self._ground in (g1, g2):
                continue
            if (g1 in self._object_geoms) != (g2 in self._object_geoms):
                depth = max(depth, -float(d.contact.dist[i]))
        return depth

    def start_pose(self, robot_pose: ArrayLike, object_pose: ArrayLike, push_dir: ArrayLike):
        """``(7,)`` object pose moved along ``push_dir`` ``(3,)`` (world, unit) until it no
        longer overlaps the robot at ``robot_pose``."""
        rpose = np.asarray(robot_pose, dtype=np.float64)
        opose = np.asarray(object_pose, dtype=np.float64).copy()
        direction = np.asarray(push_dir, dtype=np.float64)
        for _ in range(OVERLAP_ROUNDS):
            self._place(rpose, opose)
            depth = self._overlap()
            if depth <= OVERLAP_TOL:
                break
            opose[:3] += (depth + OVERLAP_TOL) * direction
        return opose

    def run(
        self,
        robot_pose: ArrayLike,
        object_pose: ArrayLike,
        twist: ArrayLike,
        duration: float,
        hidden: Sequence[HiddenParams],
        push_dir: ArrayLike | None = None,
        threads: int = 1,
    ) -> EnsembleResult:
        """Roll out the push ``twist`` ``(vx, wz)`` for ``duration`` s once per element of
        ``hidden`` from the base at ``robot_pose`` and the object at ``object_pose``
        (world ``(7,)``); ``push_dir``: the pushing link's outward normal (world, default
        the base's heading), along which an overlapping object is moved first;
        ``threads``: rollouts run on this many threads at once (the same results: each
        rollout is deterministic and independent of the others)."""
        if not (np.isfinite(duration) and duration > 0.0) or not hidden:
            msg = f"an ensemble needs a positive duration and members, got {duration}"
            raise SimError(msg)
        if threads < 1:
            msg = f"an ensemble needs threads >= 1, got {threads}"
            raise SimError(msg)
        rpose = np.asarray(robot_pose, dtype=np.float64).reshape(7)
        if push_dir is None:
            push_dir = quat_rotate(rpose[3:], np.array([1.0, 0.0, 0.0]))
        start = self.start_pose(rpose, object_pose, push_dir)
        self._place(rpose, start)
        m, d = self.model, self.data
        state = np.empty(mujoco.mj_stateSize(m, self._spec_state))
        mujoco.mj_getState(m, d, state, self._spec_state)
        control = base_controls(twist, duration, float(yaw_from_quat(rpose[3:])), self.timestep)
        # Member models are copies kept between runs (a copy costs about as much as 20
        # steps), overwritten with each run's hidden physics.
        while len(self._members) < len(hidden):
            self._members.append(copy.copy(self.model))
        pool = self._members[: len(hidden)]
        models = [self.member_model(h, into) for h, into in zip(hidden, pool, strict=True)]
        threads = min(threads, len(models))
        while len(self._datas) < threads:
            self._datas.append(mujoco.MjData(m))
        states, _ = rollout.rollout(
            models, self._datas[:threads], state[None, :], control[None, :, :],
            control_spec=mujoco.mjtState.mjSTATE_CTRL, persistent_pool=threads > 1,
        )  # fmt: skip
        final = states[:, -1, :]
        q0 = 1 + self._obj_qpos  # state = [time, qpos, ...]
        pos = final[:, q0 : q0 + 3]
        quat = quat_from_wxyz(final[:, q0 + 3 : q0 + 7])
        finite = np.isfinite(final).all(axis=1)
        up = np.where(finite[:, None], quat, np.array([0.0, 0.0, 0.0, 1.0]))
        stable = finite & ~toppled(up)
        poses = np.concatenate([pos, quat], axis=1)
        if not finite.any():
            msg = "every rollout of the ensemble became unstable"
            raise SimulationError(msg)
        return EnsembleResult(poses, start, stable)


def toppled(quats: ArrayLike) -> np.ndarray:
    """``(N,)`` (or a scalar for ``(4,)``): is each orientation ``[qx, qy, qz, qw]`` tilted
    more than :data:`TOPPLE_TILT` from upright?"""
    q = np.asarray(quats, dtype=np.float64)
    unit = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return quat_rotate(unit, np.array([0.0, 0.0, 1.0]))[..., 2] <= np.cos(TOPPLE_TILT)


def upright(pose: FloatArray) -> FloatArray:
    """``(7,)`` the pose with its tilt removed (x, y, z kept; yaw only)."""
    return make_pose(pose[:3], np.asarray(_yaw_quat(pose[3:])))


def _yaw_quat(q: FloatArray) -> FloatArray:
    from pioneer_push_predictor.geometry import quat_from_yaw

    return quat_from_yaw(float(yaw_from_quat(q)))
