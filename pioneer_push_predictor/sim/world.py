"""The simulated world: physics wrapper, push rollouts and the ray-cast Kinect.

:class:`World` wraps one MuJoCo model (robot + ground + one object, see
:mod:`pioneer_push_predictor.sim.model`). The model is compiled once per object and
cached; every rollout resets the state, so rollouts are cheap and a seed fixes the result.

Timing: physics at :data:`~pioneer_push_predictor.sim.model.TIMESTEP` (2 ms); the base's
controller runs every :data:`CONTROL_DT` (10 ms, 100 Hz): it ramps its velocity set-point
towards the commanded twist within the acceleration limits of
:mod:`pioneer_push_predictor.robot` and turns it into world-frame servo targets. Trajectories
are sampled every control step.

Poses are ``[x, y, z, qx, qy, qz, qw]`` in the world (= ``odom``) frame; MuJoCo's
``[w, x, y, z]`` is converted only here. Twists are ``(vx, wz)``: forward speed (m/s) and
yaw rate (rad/s) in ``base_link``.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor import robot
from pioneer_push_predictor.camera import CameraMount, DepthNoise
from pioneer_push_predictor.geometry import (
    compose,
    make_pose,
    quat_from_wxyz,
    quat_from_yaw,
    quat_normalize,
    quat_to_matrix,
    quat_to_wxyz,
    yaw_from_quat,
)
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.rng import RngLike, as_generator
from pioneer_push_predictor.sim.errors import SimError, SimulationError
from pioneer_push_predictor.sim.hidden import (
    CONDIM_SLIDING,
    CONDIM_TORSIONAL,
    DEFAULT_FRICTION_RANGE,
    HiddenParams,
    WorldKind,
    WorldPhysics,
    resolve_world,
)
from pioneer_push_predictor.sim.hidden import mark_offset_frame as _mark_offset_frame
from pioneer_push_predictor.sim.model import (
    BASE_JOINTS,
    GROUND,
    OBJECT_JOINT,
    SCENE_GROUP,
    compiled_model,
    robot_geoms,
)
from pioneer_push_predictor.sim.objects import ObjectSpec, load_object

#: Period of the base controller and of trajectory samples (s).
CONTROL_DT = 0.01
#: An object pose with |z| below this is "on the ground": its z is set to the rest height.
GROUND_Z_TOL = 1e-9
#: Contacts deeper than this (m) at placement count as a collision.
PENETRATION_TOL = 1e-3


@dataclass(frozen=True)
class PushResult:
    """One push rollout, sampled every :data:`CONTROL_DT`.

    ``times``: ``(T,)`` s from the start; ``object_poses``, ``robot_poses``: ``(T, 7)``
    world poses of the object frame and of ``base_link``. ``robot_contacts``: ``(T, G)``
    bool, robot geom ``g`` (named ``robot_geom_names[g]``, e.g. ``link_front``) touches the
    object at sample ``t``; ``ground_contacts``: ``(T,)`` number of object–ground contact
    points. ``friction``: the contact friction in force; ``twist``: ``(2,)`` commanded
    ``(vx, wz)``; ``duration`` (s).
    """

    times: FloatArray
    object_poses: FloatArray
    robot_poses: FloatArray
    robot_contacts: np.ndarray
    ground_contacts: np.ndarray
    robot_geom_names: tuple[str, ...]
    friction: float
    twist: FloatArray
    duration: float
    #: The push's hidden physics (``friction`` is its ground friction).
    hidden: HiddenParams | None = None

    @property
    def touched(self) -> tuple[str, ...]:
        """Robot geoms that touched the object at any time during the push."""
        hit = np.asarray(self.robot_contacts.any(axis=0))
        return tuple(n for n, h in zip(self.robot_geom_names, hit, strict=True) if h)


def _finite_pose(pose: ArrayLike, what: str) -> FloatArray:
    arr = np.asarray(pose, dtype=np.float64)
    if arr.shape != (7,):
        msg = f"{what} must be a (7,) pose [x, y, z, qx, qy, qz, qw], got shape {arr.shape}"
        raise SimError(msg)
    if not np.all(np.isfinite(arr)):
        msg = f"{what} holds non-finite values: {arr.tolist()}"
        raise SimError(msg)
    try:
        q = quat_normalize(arr[3:])
    except ValueError as err:
        msg = f"{what}: {err}"
        raise SimError(msg) from err
    return np.concatenate([arr[:3], q])


class World:
    """Robot, ground and one object in MuJoCo. Build with :meth:`from_object`.

    ``world``: the hidden physics (:class:`~pioneer_push_predictor.sim.hidden.WorldKind`):
    ``nominal`` (one friction per push for every pair, the file's mass) or ``perturbed``
    (every push draws mass, centre of mass, ground and bumper friction, torsional friction
    and contact softness; the camera is noisier and quantised unless ``noise`` is given),
    or a world file (:func:`~pioneer_push_predictor.sim.hidden.load_world_file`).
    """

    def __init__(
        self,
        spec: ObjectSpec,
        friction_range: tuple[float, float] = DEFAULT_FRICTION_RANGE,
        mount: CameraMount | None = None,
        noise: DepthNoise | None = None,
        world: WorldKind | WorldPhysics | str = WorldKind.NOMINAL,
    ) -> None:
        lo, hi = friction_range
        if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 < lo <= hi):
            msg = f"friction range must satisfy 0 < low <= high, got {friction_range}"
            raise SimError(msg)
        self.spec = spec
        self.friction_range = (float(lo), float(hi))
        self.physics = resolve_world(world)
        self.mount = mount if mount is not None else CameraMount()
        self.noise = noise if noise is not None else self.physics.noise
        self.model = copy.copy(compiled_model(spec))
        self.data = mujoco.MjData(self.model)
        m = self.model
        n_sub = round(CONTROL_DT / m.opt.timestep)
        if n_sub < 1 or abs(n_sub * m.opt.timestep - CONTROL_DT) > 1e-12:
            msg = f"control step {CONTROL_DT} s is not a multiple of the physics step"
            raise SimError(msg)
        self._n_sub = n_sub
        self._base_qpos = [m.jnt_qposadr[m.joint(j).id] for j in BASE_JOINTS]
        self._base_dof = [m.jnt_dofadr[m.joint(j).id] for j in BASE_JOINTS]
        self._obj_qpos = m.jnt_qposadr[m.joint(OBJECT_JOINT).id]
        self._obj_dof = m.jnt_dofadr[m.joint(OBJECT_JOINT).id]
        self.robot_geom_names = tuple(g.name for g in robot_geoms())
        robot_ids = [m.geom(n).id for n in self.robot_geom_names]
        self._robot_geom_index = np.full(m.ngeom, -1)
        self._robot_geom_index[robot_ids] = np.arange(len(robot_ids))
        self._object_geom = np.zeros(m.ngeom, dtype=bool)
        self._object_geom[
            m.body("object").geomadr[0] : m.body("object").geomadr[0] + m.body("object").geomnum[0]
        ] = True
        self._ground = m.geom(GROUND).id
        self._geomgroup = np.zeros(6, dtype=np.uint8)
        self._geomgroup[SCENE_GROUP] = 1
        intr = self.mount.intrinsics
        self._rays_optical = intr.ray_directions().reshape(-1, 3)
        self._ray_geomid = np.full(len(self._rays_optical), -1, dtype=np.int32)
        self._ray_dist = np.zeros(len(self._rays_optical))
        self._render_data: mujoco.MjData | None = None  # for snapshots (depth_cloud)
        self._setpoint = np.zeros(2)
        self._command = np.zeros(2)
        ground_geom = m.geom(GROUND).id
        self._ground_pairs = np.flatnonzero(
            (m.pair_geom1 == ground_geom) | (m.pair_geom2 == ground_geom)
        )
        self._robot_pairs = np.setdiff1d(np.arange(m.npair), self._ground_pairs)
        self._body = m.body("object").id
        self._nominal_mass = float(m.body_mass[self._body])
        self._nominal_inertia = m.body_inertia[self._body].copy()
        self._nominal_ipos = m.body_ipos[self._body].copy()
        self._frame_flags = (int(m.body_sameframe[self._body]), int(m.body_simple[self._body]))
        self._nominal_pairs = (
            m.pair_friction.copy(), m.pair_solref.copy(), m.pair_solimp.copy(), m.pair_dim.copy()
        )  # fmt: skip
        self.friction = float(np.mean(self.friction_range))
        self._const_key = (self._nominal_mass, (0.0, 0.0, 0.0))
        self.hidden = HiddenParams.nominal(self.friction)

    @classmethod
    def from_object(
        cls,
        obj: ObjectSpec | str,
        friction_range: tuple[float, float] = DEFAULT_FRICTION_RANGE,
        mount: CameraMount | None = None,
        noise: DepthNoise | None = None,
        world: WorldKind | WorldPhysics | str = WorldKind.NOMINAL,
    ) -> World:
        """A world holding ``obj`` (a spec, a library name or an object file path)."""
        spec = obj if isinstance(obj, ObjectSpec) else load_object(obj)
        return cls(spec, friction_range, mount, noise, world)

    @property
    def kind(self) -> WorldKind:
        return self.physics.kind

    # ------------------------------------------------------------------ state

    @property
    def time(self) -> float:
        """Simulated seconds since the last :meth:`place`."""
        return float(self.data.time)

    def sample_friction(self, rng: RngLike = None) -> float:
        """The object's own friction if its file fixes one, else uniform in the range."""
        if self.spec.friction is not None:
            return float(self.spec.friction)
        return float(as_generator(rng).uniform(*self.friction_range))

    def sample_hidden(self, rng: RngLike = None) -> HiddenParams:
        """One push's hidden physics: nominal (:meth:`sample_friction` for every pair, the
        file's mass) or drawn from the perturbed world's ranges."""
        if self.kind is WorldKind.PERTURBED:
            return self.physics.ranges.sample(self.spec.height, rng)
        return HiddenParams.nominal(self.sample_friction(rng))

    def set_friction(self, friction: float) -> None:
        """Set the sliding friction of every contact pair (robot–object, object–ground),
        everything else nominal."""
        if not (np.isfinite(friction) and friction > 0.0):
            msg = f"friction must be positive and finite, got {friction}"
            raise SimError(msg)
        self.set_hidden(HiddenParams.nominal(friction))

    def set_hidden(self, hidden: HiddenParams) -> None:
        """Make ``hidden`` the object's physics (mass, centre of mass, pair friction,
        torsion and softness). The inertia scales with the mass; an offset centre of mass
        keeps the inertia about it (the object's shape does not change)."""
        m = self.model
        friction, solref, solimp, dim = (a.copy() for a in self._nominal_pairs)
        g, r = self._ground_pairs, self._robot_pairs
        friction[g, 0:2] = hidden.ground_friction
        friction[r, 0:2] = hidden.bumper_friction
        if hidden.torsion > 0.0:
            friction[g, 2] = hidden.torsion
            dim[g] = CONDIM_TORSIONAL
        else:
            dim[g] = CONDIM_SLIDING
        solref[g] = hidden.solref
        solimp[g] = hidden.solimp
        solref[r] = hidden.bumper_solref
        solimp[r] = hidden.bumper_solimp
        m.pair_friction[:] = friction
        m.pair_solref[:] = solref
        m.pair_solimp[:] = solimp
        m.pair_dim[:] = dim
        mass = self._nominal_mass if hidden.mass is None else float(hidden.mass)
        m.body_mass[self._body] = mass
        m.body_inertia[self._body] = self._nominal_inertia * (mass / self._nominal_mass)
        m.body_ipos[self._body] = self._nominal_ipos + np.asarray(hidden.com_offset)
        _mark_offset_frame(m, self._body, hidden, self._frame_flags)
        if (mass, hidden.com_offset) != self._const_key:
            # Mass-dependent constants (invweight0: the constraint regulariser's scale).
            mujoco.mj_setConst(m, self.data)
            self._const_key = (mass, hidden.com_offset)
        self.friction = float(hidden.ground_friction)
        self.hidden = hidden

    def place(
        self,
        robot_pose: ArrayLike,
        object_pose: ArrayLike,
        friction: float | HiddenParams,
    ) -> None:
        """Reset the state: base at ``robot_pose`` (planar: x, y, yaw), object at ``object_pose``.

        An object pose with ``z == 0`` is set on the ground (``z = rest_height``). Both
        start at rest; the controller's set-point is zeroed. Raises :class:`SimError` for
        non-finite poses or friction; the world is unchanged then.
        """
        rpose = _finite_pose(robot_pose, "robot pose")
        opose = _finite_pose(object_pose, "object pose")
        if abs(opose[2]) < GROUND_Z_TOL:
            opose[2] = self.spec.rest_height
        if isinstance(friction, HiddenParams):
            self.set_hidden(friction)
        else:
            self.set_friction(friction)
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self._base_qpos] = [rpose[0], rpose[1], yaw_from_quat(rpose[3:])]
        d.qpos[self._obj_qpos : self._obj_qpos + 3] = opose[:3]
        d.qpos[self._obj_qpos + 3 : self._obj_qpos + 7] = quat_to_wxyz(opose[3:])
        self._setpoint[:] = 0.0
        self._command[:] = 0.0
        d.ctrl[:] = 0.0
        mujoco.mj_forward(m, d)

    def robot_pose(self) -> FloatArray:
        """``(7,)`` world pose of ``base_link`` (on the ground, yaw only)."""
        x, y, yaw = self.data.qpos[self._base_qpos]
        return make_pose([x, y, 0.0], quat_from_yaw(yaw))

    def robot_twist(self) -> FloatArray:
        """``(2,)`` measured ``(vx, wz)`` of the base in ``base_link``."""
        vx, vy, wz = self.data.qvel[self._base_dof]
        yaw = self.data.qpos[self._base_qpos[2]]
        return np.array([np.cos(yaw) * vx + np.sin(yaw) * vy, wz])

    def object_pose(self) -> FloatArray:
        """``(7,)`` world pose of the object frame."""
        q = self.data.qpos[self._obj_qpos : self._obj_qpos + 7]
        return make_pose(q[:3], quat_from_wxyz(q[3:]))

    def camera_pose(self) -> FloatArray:
        """``(7,)`` world pose of ``camera_depth_optical_frame``."""
        return compose(self.robot_pose(), self.mount.base_T_optical)

    def contacts(self) -> tuple[np.ndarray, int, float]:
        """``(robot geoms touching the object (G,) bool, object–ground points, deepest
        robot–object penetration (m, ≥ 0))`` of the current state."""
        d = self.data
        touching = np.zeros(len(self.robot_geom_names), dtype=bool)
        ground = 0
        depth = 0.0
        if d.ncon:
            geom = d.contact.geom[: d.ncon]
            dist = d.contact.dist[: d.ncon]
            for (g1, g2), dd in zip(geom, dist, strict=True):
                if dd > 0.0:
                    continue
                if g2 == self._ground or g1 == self._ground:
                    ground += 1
                    continue
                r = max(self._robot_geom_index[g1], self._robot_geom_index[g2])
                if r >= 0:
                    touching[r] = True
                    depth = max(depth, -float(dd))
        return touching, ground, depth

    # ------------------------------------------------------------------ stepping

    def set_command(self, twist: ArrayLike) -> None:
        """The twist ``(vx, wz)`` the controller tracks from now on."""
        cmd = np.asarray(twist, dtype=np.float64)
        if cmd.shape != (2,) or not np.all(np.isfinite(cmd)):
            msg = f"twist must be finite (vx, wz), got {np.asarray(twist).tolist()}"
            raise SimError(msg)
        self._command = np.clip(cmd, -robot.MAX_LINEAR_SPEED, robot.MAX_LINEAR_SPEED)

    def _control_step(self) -> None:
        d = self.data
        dv_max = np.array([robot.MAX_LINEAR_ACCEL, robot.MAX_ANGULAR_ACCEL]) * CONTROL_DT
        self._setpoint += np.clip(self._command - self._setpoint, -dv_max, dv_max)
        v, w = self._setpoint
        yaw = d.qpos[self._base_qpos[2]]
        d.ctrl[:] = [v * np.cos(yaw), v * np.sin(yaw), w]
        mujoco.mj_step(self.model, d, nstep=self._n_sub)

    def _check(self) -> None:
        d = self.data
        warnings = d.warning.number  # one array (iterating d.warning costs ~0.3 ms)
        if warnings.any() or not np.isfinite(d.qpos).all():
            names = [mujoco.mjtWarning(i).name for i, n in enumerate(warnings) if n]
            msg = (
                f"MuJoCo became unstable at t = {d.time:.3f} s (warnings: {names or 'NaN state'})"
            )
            raise SimulationError(msg)

    def step(self, duration: float) -> None:
        """Advance by ``duration`` s (rounded to whole control steps) under the command."""
        for _ in range(max(0, round(duration / CONTROL_DT))):
            self._control_step()
        self._check()

    # ------------------------------------------------------------------ rollouts

    def push(
        self,
        robot_pose: ArrayLike,
        object_pose: ArrayLike,
        twist: ArrayLike,
        duration: float,
        friction: float | None = None,
        rng: RngLike = None,
        hidden: HiddenParams | None = None,
    ) -> PushResult:
        """Place robot and object, hold ``twist`` for ``duration`` s, return the rollout.

        The push's physics: ``hidden`` if given, else the nominal physics with ``friction``,
        else drawn from ``rng`` (:meth:`sample_hidden`: the world's kind decides). The same
        inputs and seed give the same result.
        """
        if not (np.isfinite(duration) and duration > 0.0):
            msg = f"duration must be positive, got {duration}"
            raise SimError(msg)
        if hidden is None:
            hidden = (
                self.sample_hidden(rng) if friction is None else HiddenParams.nominal(friction)
            )
        mu = hidden.ground_friction
        self.place(robot_pose, object_pose, hidden)
        self.set_command(twist)
        n = max(1, round(duration / CONTROL_DT))
        g = len(self.robot_geom_names)
        obj = np.empty((n + 1, 7))
        rob = np.empty((n + 1, 7))
        touch = np.zeros((n + 1, g), dtype=bool)
        ground = np.zeros(n + 1, dtype=np.int64)
        d = self.data
        oq = self._obj_qpos
        base = np.empty((n + 1, 3))
        quats = np.empty((n + 1, 4))
        for k in range(n + 1):
            if k:
                self._control_step()
            base[k] = d.qpos[self._base_qpos]
            obj[k, :3] = d.qpos[oq : oq + 3]
            quats[k] = d.qpos[oq + 3 : oq + 7]
            if d.ncon:
                touch[k], ground[k], _ = self.contacts()
        self._check()
        obj[:, 3:] = quat_from_wxyz(quats)
        rob[:, :2] = base[:, :2]
        rob[:, 2] = 0.0
        rob[:, 3:] = quat_from_yaw(base[:, 2])
        return PushResult(
            times=np.arange(n + 1, dtype=np.float64) * CONTROL_DT,
            object_poses=obj,
            robot_poses=rob,
            robot_contacts=touch,
            ground_contacts=ground,
            robot_geom_names=self.robot_geom_names,
            friction=mu,
            twist=np.asarray(twist, dtype=np.float64).copy(),
            duration=n * CONTROL_DT,
            hidden=hidden,
        )

    # ------------------------------------------------------------------ camera

    def snapshot(self) -> FloatArray:
        """A copy of the state (``qpos``) that :meth:`depth_cloud` can render later, from
        another thread, while this world steps on."""
        return self.data.qpos.copy()

    def depth_cloud(self, rng: RngLike = None, state: ArrayLike | None = None) -> np.ndarray:
        """``(H, W, 3)`` float32 organized cloud in ``camera_depth_optical_frame``.

        Rays through every pixel hit the object (MuJoCo ray casting, robot geoms excluded)
        and the ground plane ``z = 0`` (intersected analytically); the z-depth gets axial Gaussian
        noise σ(z) of :attr:`noise`; returns outside ``[min_range, max_range]`` and misses
        are NaN (all three coordinates).

        ``state``: a :meth:`snapshot` to render instead of the current state. It is rendered
        on a private ``MjData``, so one thread may render a snapshot while another steps the
        world (one snapshot render at a time).
        """
        if state is None:
            self._ray_geomid[:] = -1
            self._ray_dist[:] = -1.0
            return self._render(self.data, rng, self._ray_geomid, self._ray_dist)
        qpos = np.asarray(state, dtype=np.float64)
        if qpos.shape != (self.model.nq,):
            msg = f"a snapshot is a ({self.model.nq},) qpos, got shape {qpos.shape}"
            raise SimError(msg)
        if self._render_data is None:
            self._render_data = mujoco.MjData(self.model)
        self._render_data.qpos[:] = qpos
        geomid = np.full(len(self._rays_optical), -1, dtype=np.int32)
        dist = np.full(len(self._rays_optical), -1.0)
        return self._render(self._render_data, rng, geomid, dist)

    def _render(
        self, d: mujoco.MjData, rng: RngLike, ray_geomid: np.ndarray, ray_dist: np.ndarray
    ) -> np.ndarray:
        m = self.model
        mujoco.mj_kinematics(m, d)
        intr = self.mount.intrinsics
        x, y, yaw = d.qpos[self._base_qpos]
        cam = compose(make_pose([x, y, 0.0], quat_from_yaw(yaw)), self.mount.base_T_optical)
        rot = quat_to_matrix(cam[3:])
        vec = self._rays_optical @ rot.T
        # Cast MuJoCo rays only where they can meet the object's bounding sphere.
        centre, radius = self._object_bound(d)
        rel = centre - cam[:3]
        along = vec @ rel
        norm2 = np.einsum("ij,ij->i", vec, vec)
        miss2 = rel @ rel - along**2 / norm2
        near = np.flatnonzero((along > 0.0) & (miss2 <= radius**2))
        if len(near):
            sub = np.ascontiguousarray(vec[near])
            geomid = np.zeros(len(near), dtype=np.int32)
            dist = np.zeros(len(near))
            mujoco.mj_multiRay(
                m,
                d,
                cam[:3].copy(),
                sub.reshape(-1),
                self._geomgroup,
                0,
                -1,
                geomid,
                dist,
                None,
                len(near),
                2.0 * intr.max_range,
            )
            ray_geomid[near] = geomid
            ray_dist[near] = dist
        z = ray_dist.copy()
        z[z < 0.0] = np.inf
        # The ground plane z = 0, analytically: camera height + t * vec_z = 0.
        down = vec[:, 2] < 0.0
        t_ground = np.full(len(vec), np.inf)
        t_ground[down] = -cam[2] / vec[down, 2]
        ray_geomid[t_ground < z] = self._ground
        z = np.minimum(z, t_ground)
        hit = np.isfinite(z)
        gen = as_generator(rng)
        z[hit] += self.noise.sigma(z[hit]) * gen.standard_normal(int(hit.sum()))
        hit &= z > 0.0
        z[hit] = self.noise.quantize(z[hit])
        valid = hit & (z >= intr.min_range) & (z <= intr.max_range)
        z[~valid] = np.nan
        points = self._rays_optical * z[:, None]
        return points.reshape(intr.height, intr.width, 3).astype(np.float32)

    def _object_bound(self, d: mujoco.MjData) -> tuple[FloatArray, float]:
        """Centre (world) and radius of a sphere holding every object geom (in ``d``)."""
        ids = np.flatnonzero(self._object_geom)
        centres = d.geom_xpos[ids]
        centre = centres.mean(axis=0)
        radius = np.max(np.linalg.norm(centres - centre, axis=1) + self.model.geom_rbound[ids])
        return centre, float(radius)

    def camera_sees_object(self) -> bool:
        """Whether any noiseless ray of the current camera pose hits the object."""
        saved = self.noise
        self.noise = DepthNoise(scale=0.0)
        try:
            self.depth_cloud(0)
        finally:
            self.noise = saved
        hits = self._ray_geomid[self._ray_geomid >= 0]
        return bool(np.any(self._object_geom[hits]))
