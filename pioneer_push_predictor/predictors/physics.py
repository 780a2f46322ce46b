"""The ``physics`` predictor: reconstruct the object from the shot, simulate the push.

No CAD model and no training. From the shot's features alone (positions and normals, what
``/surface_features`` carries; the raw points and the camera pose only when
:attr:`PhysicsSettings.use_points` / :attr:`PhysicsSettings.use_camera` say so) it builds
an upright prism (:func:`~pioneer_push_predictor.reconstruction.reconstruct`), draws an
ensemble of plausible hidden physics (:data:`PHYSICS_PRIOR`: mass, centre of mass, ground
and bumper friction, torsion, softness) and of depths for the part of the shape the shot
cannot show, rolls the requested push out for every member in one batched MuJoCo call
(:class:`~pioneer_push_predictor.sim.ensemble.PushEnsemble`) and returns:

- the members' final poses of the tracked object frame (the features' ``object_pose``),
  the likeliest :attr:`PhysicsSettings.keep` first, with ``log_likelihoods`` the log of a
  Gaussian kernel density over the whole ensemble at each;
- ``covariances`` ``(K, 3, 3)`` over the final ``(x, y, yaw)`` such that the mixture of
  the kept predictions weighted by the softmax of their log-likelihoods (the project's
  reading of a prediction's density) has the ensemble density's mean and covariance.

Method, settings and failure cases: ``docs/physics_predictor.md``.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np

from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.geometry import (
    compose,
    inverse,
    quat_conjugate,
    quat_from_yaw,
    quat_multiply,
    quat_rotate,
    quat_to_matrix,
    relative,
    wrap_angle,
    yaw_from_quat,
)
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.learning import PushPrediction
from pioneer_push_predictor.learning.calibration import CHECK_LENGTH
from pioneer_push_predictor.metrics import PlanarMixture
from pioneer_push_predictor.predictors.base import (
    Family,
    GroundTruth,
    PredictorResources,
    PredictorSpec,
    PushQuery,
    ShotMemo,
    register,
)
from pioneer_push_predictor.predictors.errors import PredictorError
from pioneer_push_predictor.reconstruction import (
    Completion,
    Reconstruction,
    ReconstructionError,
    ReconstructionSettings,
    reconstruct,
)
from pioneer_push_predictor.sim.ensemble import PushEnsemble
from pioneer_push_predictor.sim.errors import SimError, SimulationError
from pioneer_push_predictor.sim.hidden import (
    DEFAULT_FRICTION_RANGE,
    HiddenParams,
    PerturbationRanges,
    WorldKind,
    resolve_world,
)

#: The physics predictor's prior over what a shot cannot show: the plausible range of each
#: hidden parameter of a household object pushed over a floor by a rubber bumper (the same
#: reasoning, and so the same numbers, as the perturbed world: docs/perturbed_world.md).
PHYSICS_PRIOR = PerturbationRanges()
#: Kernel floors ``(σ_x, σ_y, σ_yaw)`` per completion, fitted on validation shapes in both
#: worlds (``scripts/physics_calibration.py``, results/physics_calibration/summary.json).
COMPLETION_FLOORS: dict[str, tuple[float, float, float]] = {}
#: Physics step of the predictor's rollouts (s): 20 ms, 10 × the world's (each step carries
#: the mean of the base's two 10 ms commands). With :data:`PHYSICS_MEMBERS` it costs
#: 0.68–0.69 × the 10 ms step with 12 members (``bench/bench_physics_variants.py``,
#: interleaved), and on 210 validation pushes it was no less accurate
#: (best prediction's mean d_norm nominal 0.0123 vs 0.0121, perturbed 0.0314 vs 0.0315;
#: mean over the kept ones 0.0144 vs 0.0162 and 0.0332 vs 0.0340), its density a little
#: less sharp (perturbed cover90 0.90 vs 0.92, NLL −6.76 vs −6.94;
#: ``scripts/physics_calibration.py --timestep --members``, docs/physics_predictor.md).
PHYSICS_TIMESTEP = 0.02
#: Ensemble size: the ten kept predictions are the likeliest of sixteen.
PHYSICS_MEMBERS = 16
#: The kernel floor ``(σ_x, σ_y, σ_yaw)`` (m, m, rad): what the ensemble does not sample
#: (the reconstruction's own error), set by hand (11 mm, 3°).
PHYSICS_FLOOR: tuple[float, float, float] = (0.011, 0.011, float(np.deg2rad(3.0)))
#: The density's heavy tail ``(weight, variance factor)``: a share of each kept
#: prediction's mass is that much wider — what a reconstruction gone wrong or an unlucky
#: draw of the hidden physics does to a few pushes. Fitted on the perturbed world's
#: validation pushes with the floor above (``scripts/physics_calibration.py``,
#: ``tail_check`` → ``tail_only``; docs/physics_predictor.md says why the floor is not
#: fitted with it). Refitted after the harmonic round test and the regular polygons
#: (2.9 % × 5.79, results/physics_calibration/summary.json) it scored the same on those
#: pushes (mean NLL −7.122 vs −7.113, cover90 0.93 vs 0.94), so it stays.
PHYSICS_TAIL: tuple[float, float] = (0.051, 9.14)
#: Reconstructions kept for the shots seen last (each keeps its shot's features alive).
RECONSTRUCTIONS_KEPT = 8
#: Compiled shapes (one per reconstructed shape, depth level and heading) kept, the newest.
ENSEMBLES_KEPT = 64
#: Compiled shapes the learned predictors' check keeps: a shot's pushes share one.
CHECK_ENSEMBLES_KEPT = 2


@dataclass(frozen=True)
class PhysicsSettings:
    """Everything the physics predictor is tuned by (on validation shapes only).

    ``members``: ensemble size; ``keep``: predictions returned (None: every member);
    ``timestep``: physics step of the rollouts (s); ``prior``: hidden-physics prior;
    ``depth_scale``, ``depth_levels``: the stretch of the unseen part of the shape along
    the view takes one of this many log-spaced levels over this range; ``floor``:
    ``(σ_x, σ_y, σ_yaw)`` added to the kernel bandwidth (m, m, rad) — what the ensemble
    does not sample (the reconstruction's own error) — and ``completion_floors`` the floor
    per kind of completion (``Completion`` value → floor; a kind not listed gets
    ``floor``), fitted on validation shapes by ``scripts/physics_calibration.py``: a
    footprint read from a seen top is nearly exact, a completed one is not;
    ``tail``: the density's heavy tail ``(weight, variance factor)``
    (:data:`PHYSICS_TAIL`); ``use_points`` / ``use_camera``: use the shot's raw points /
    the camera position when the query has them (the predictor node has neither);
    ``threads``: the rollouts of one prediction run on this many threads (the same
    predictions; less wall time where cores are free, the same CPU time).
    """

    members: int = PHYSICS_MEMBERS
    keep: int | None = 10
    timestep: float = PHYSICS_TIMESTEP
    prior: PerturbationRanges = field(default_factory=PerturbationRanges)
    depth_scale: tuple[float, float] = (0.75, 1.33)
    depth_levels: int = 3
    floor: tuple[float, float, float] = PHYSICS_FLOOR
    completion_floors: Mapping[str, tuple[float, float, float]] = field(
        default_factory=lambda: dict(COMPLETION_FLOORS)
    )
    tail: tuple[float, float] = PHYSICS_TAIL
    use_points: bool = False
    use_camera: bool = False
    reconstruction: ReconstructionSettings = field(default_factory=ReconstructionSettings)
    threads: int = 1

    def __post_init__(self) -> None:
        if self.members < 1 or (self.keep is not None and self.keep < 1) or self.threads < 1:
            msg = f"physics settings need members >= 1, keep >= 1 and threads >= 1: {self}"
            raise PredictorError(msg)

    def floor_for(self, completion: Completion | str) -> tuple[float, float, float]:
        """The kernel floor of a reconstruction completed as ``completion``."""
        key = completion.value if isinstance(completion, Completion) else str(completion)
        return tuple(self.completion_floors.get(key, self.floor))  # type: ignore[return-value]


@dataclass(frozen=True)
class PhysicsEnsemble:
    """One push simulated for an ensemble: ``finals`` ``(N, 7)`` final world poses of the
    tracked frame ``start`` (the features' object pose); ``planar`` ``(N, 3)`` their
    ``(x, y, yaw)`` with yaw unwrapped about the start; ``hidden`` and ``depth_scales`` of
    the members; the ``reconstruction``."""

    start: FloatArray
    finals: FloatArray
    planar: FloatArray
    hidden: tuple[HiddenParams, ...]
    depth_scales: FloatArray
    reconstruction: Reconstruction


def planar_poses(poses: FloatArray, start: FloatArray) -> FloatArray:
    """``(N, 3)`` ``(x, y, yaw)`` of world poses ``(N, 7)``, yaw within π of ``start``'s."""
    yaw0 = float(yaw_from_quat(start[3:]))
    yaw = yaw0 + wrap_angle(yaw_from_quat(poses[:, 3:]) - yaw0)
    return np.c_[poses[:, :2], yaw]


def lift_planar(start: FloatArray, finals: FloatArray) -> FloatArray:
    """World poses ``(N, 7)`` of ``start`` moved in the plane as ``finals`` moved: their x,
    y and yaw change; ``start``'s height and tilt."""
    turn = quat_multiply(finals[:, 3:], quat_conjugate(start[3:]))
    out = np.empty_like(finals)
    out[:, :2] = finals[:, :2]
    out[:, 2] = start[2]
    out[:, 3:] = quat_multiply(quat_from_yaw(yaw_from_quat(turn)), start[3:])
    return out


def poses_at_planar(start: FloatArray, planar: FloatArray) -> FloatArray:
    """World poses ``(N, 7)`` of ``start`` at planar ``(x, y, yaw)`` ``(N, 3)`` (the height
    and tilt of ``start``)."""
    yaw0 = float(yaw_from_quat(start[3:]))
    out = np.empty((len(planar), 7))
    out[:, :2] = planar[:, :2]
    out[:, 2] = start[2]
    turn = quat_from_yaw(planar[:, 2] - yaw0)
    out[:, 3:] = quat_multiply(turn, np.broadcast_to(start[3:], (len(planar), 4)))
    return out


def kernel_density(planar: FloatArray, floor: tuple[float, float, float]) -> PlanarMixture:
    """Equal-weight Gaussian kernels on ``planar`` ``(N, 3)``: Scott's bandwidth of the
    ensemble's covariance plus ``floor`` ² on the diagonal."""
    n = len(planar)
    cov = np.cov(planar.T) if n > 1 else np.zeros((3, 3))
    scott = n ** (-2.0 / 7.0)
    bandwidth = scott * cov + np.diag(np.square(floor))
    return PlanarMixture(
        np.full(n, 1.0 / n), planar.copy(), np.broadcast_to(bandwidth, (n, 3, 3)).copy()
    )


def _mixture_moments(weights: FloatArray, means: FloatArray, covs: FloatArray):
    mean = weights @ means
    d = means - mean
    return mean, np.einsum("k,ki,kj->ij", weights, d, d) + np.einsum("k,kij->ij", weights, covs)


def _psd(matrix: FloatArray, floor: FloatArray) -> FloatArray:
    vals, vecs = np.linalg.eigh(0.5 * (matrix + matrix.T))
    out = (vecs * np.maximum(vals, 0.0)) @ vecs.T
    return out + floor


def kept_density(
    density: PlanarMixture, keep: int | None, spread: PlanarMixture | None = None
) -> tuple[np.ndarray, FloatArray, FloatArray]:
    """``(order, log-likelihoods, covariances)`` of the ``keep`` likeliest kernels of an
    ensemble density, best first: log-likelihoods are the density's log at each centre;
    the covariances make the softmax-weighted mixture of the kept centres match the
    covariance of ``spread`` (default: the density itself; never below its kernel)."""
    order, ll = _likeliest(density, keep)
    return order, ll, _matched_covariances(density, density.means[order], ll, spread)


def _likeliest(density: PlanarMixture, keep: int | None) -> tuple[np.ndarray, FloatArray]:
    """Indices of the ``keep`` kernels with the highest density at their centres, best
    first, and those log densities."""
    loglik = density.log_pdf(density.means)
    order = np.argsort(-loglik, kind="stable")
    if keep is not None:
        order = order[: min(keep, len(order))]
    return order, loglik[order]


def centred_density(
    density: PlanarMixture,
    keep: int | None,
    centring: float,
    spread: PlanarMixture | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``(centres (K, 3), log-likelihoods, covariances)``: the ``keep`` likeliest kernels
    of an ensemble density (:func:`kept_density`), each moved ``centring`` of the way to
    the density's weighted mean (0: the kernels' own centres, 1: all at the mean), then
    ordered best first by the density's log at the moved centres; the covariances make
    the kept mixture match ``spread``'s covariance as in :func:`kept_density`, so moving
    the centres narrows where the predictions lie, not the density they carry."""
    if not 0.0 <= centring <= 1.0:
        msg = f"centring must be within [0, 1], not {centring}"
        raise PredictorError(msg)
    order, _ = _likeliest(density, keep)
    mean = density.weights @ density.means
    centres = mean + (1.0 - centring) * (density.means[order] - mean)
    ll = density.log_pdf(centres)
    best = np.argsort(-ll, kind="stable")
    centres, ll = centres[best], ll[best]
    return centres, ll, _matched_covariances(density, centres, ll, spread)


def _matched_covariances(
    density: PlanarMixture, centres: FloatArray, ll: FloatArray, spread: PlanarMixture | None
) -> FloatArray:
    """One covariance per kept centre: the density's kernel plus what the softmax(``ll``)
    weighted centres lack of ``spread``'s (default ``density``'s) covariance."""
    w = np.exp(ll - ll.max())
    w /= w.sum()
    ref = density if spread is None else spread
    _, full = _mixture_moments(ref.weights, ref.means, ref.covariances)
    _, kept_cov = _mixture_moments(w, centres, np.zeros((len(centres), 3, 3)))
    kernel = density.covariances[0]
    extra = _psd(full - kept_cov - kernel, np.zeros((3, 3)))
    return np.broadcast_to(kernel + extra, (len(centres), 3, 3)).copy()


class PhysicsPredictor:
    """See the module docstring. Compiled ensembles are kept per reconstructed shape."""

    def __init__(
        self, settings: PhysicsSettings | None = None, ensembles_kept: int = ENSEMBLES_KEPT
    ) -> None:
        """``ensembles_kept``: compiled shapes kept (the newest; each holds a MuJoCo model and
        its data)."""
        self.settings = settings or PhysicsSettings()
        self.ensembles_kept = max(int(ensembles_kept), 1)
        self._ensembles: dict[tuple, PushEnsemble] = {}
        self._reconstructions: ShotMemo[Reconstruction] = ShotMemo(RECONSTRUCTIONS_KEPT)

    # ------------------------------------------------------------------ shape

    def reconstruct(self, query: PushQuery) -> Reconstruction:
        """The query's shot as a prism (cached per features object)."""
        s = self.settings
        features: SurfaceFeatures = query.features
        camera = None
        if s.use_camera and query.camera_pose is not None:
            camera = np.asarray(query.camera_pose, dtype=np.float64)[:3]

        def build() -> Reconstruction:
            normals = quat_to_matrix(features.poses[:, 3:])[:, :, 2]
            points = features.points if s.use_points else None
            try:
                return reconstruct(features.positions, normals, camera, points, s.reconstruction)
            except ReconstructionError as err:
                msg = f"no collision shape from this shot: {err}"
                raise PredictorError(msg) from err

        return self._reconstructions.get(features, build, (camera is not None, s.use_points))

    def _ensemble(self, rec: Reconstruction, scale: float, yaw: float) -> PushEnsemble:
        shape = rec.with_depth_scale(scale)
        key = (shape.footprint.round(5).tobytes(), round(shape.height, 5), round(yaw, 6))
        if key not in self._ensembles:
            while len(self._ensembles) >= self.ensembles_kept:
                del self._ensembles[next(iter(self._ensembles))]  # the oldest
            try:
                spec = shape.spec(mass=0.5, yaw=yaw)
                self._ensembles[key] = PushEnsemble(spec, self.settings.timestep)
            except (SimError, ValueError) as err:
                msg = f"the reconstructed shape cannot be simulated: {err}"
                raise PredictorError(msg) from err
        return self._ensembles[key]

    # ------------------------------------------------------------------ ensemble

    def simulate(self, query: PushQuery, rng: np.random.Generator) -> PhysicsEnsemble:
        """The query's push for :attr:`PhysicsSettings.members` members."""
        s = self.settings
        rec = self.reconstruct(query)
        b = np.asarray(query.features.object_pose, dtype=np.float64)
        hidden = tuple(s.prior.sample(rec.height, rng) for _ in range(s.members))
        if rec.completion.value in ("top", "circle"):
            scales = np.ones(s.members)
        else:
            # A few stretch levels (log-spaced over the range), drawn per member: each
            # level is one compiled shape, kept for the shot's further pushes.
            lo, hi = np.log(s.depth_scale)
            levels = np.exp(np.linspace(lo, hi, s.depth_levels))
            scales = levels[rng.integers(len(levels), size=s.members)]
        # Members share an ensemble (one rollout call) per distinct shape.
        groups: dict[float, list[int]] = {}
        for i, sc in enumerate(np.round(scales, 3)):
            groups.setdefault(float(sc), []).append(i)
        finals = np.full((s.members, 7), np.nan)
        ok = np.zeros(s.members, dtype=bool)
        for scale, idx in groups.items():
            try:
                finals[idx], ok[idx] = self.rollout(query, rec, scale, [hidden[i] for i in idx])
            except (SimError, SimulationError):
                continue
        if not ok.any():
            msg = "every rollout of the reconstructed shape failed or toppled"
            raise PredictorError(msg)
        kept = tuple(h for h, k in zip(hidden, ok, strict=True) if k)
        return PhysicsEnsemble(b, finals[ok], planar_poses(finals[ok], b), kept, scales[ok], rec)

    def rollout(
        self, query: PushQuery, rec: Reconstruction, scale: float, hidden: list[HiddenParams]
    ) -> tuple[FloatArray, FloatArray]:
        """The query's push of ``rec`` stretched by ``scale`` for each of ``hidden``: the
        tracked frame's final world poses ``(n, 7)`` and whether each stayed upright."""
        b = np.asarray(query.features.object_pose, dtype=np.float64)
        yaw = float(yaw_from_quat(b[3:]))
        a = query.action
        push_dir = quat_rotate(query.link_pose[3:], np.array([1.0, 0.0, 0.0]))
        push_dir[2] = 0.0
        push_dir /= max(float(np.linalg.norm(push_dir)), 1e-9)
        assert query.robot_pose is not None  # set in PushQuery.__post_init__
        result = self._ensemble(rec, scale, yaw).run(
            query.robot_pose, rec.with_depth_scale(scale).frame(yaw),
            (a.linear_x, a.angular_z), a.duration, hidden, push_dir, self.settings.threads,
        )  # fmt: skip
        # The object's rigid motion in the world, applied to the tracked frame b.
        motion = compose(result.final_poses, inverse(result.start_pose))
        return lift_planar(b, compose(motion, b)), np.asarray(result.stable, dtype=bool)

    # ------------------------------------------------------------------ prediction

    def predict(
        self, query: PushQuery, rng: np.random.Generator, truth: GroundTruth | None = None
    ) -> PushPrediction:
        del truth  # from the shot only
        t0 = time.perf_counter()
        ens = self.simulate(query, rng)
        keep = query.num_predictions or self.settings.keep
        return prediction_from_planar(
            query, ens.start, ens.finals,
            kernel_density(ens.planar, self.settings.floor_for(ens.reconstruction.completion)),
            keep,
            t0, {"completion": ens.reconstruction.completion.value,
                 "members": str(len(ens.finals))},
            tail=self.settings.tail,
        )  # fmt: skip


#: The check's ground and bumper friction: the middle of the nominal world's range (0.25).
CHECK_FRICTION = float(np.mean(DEFAULT_FRICTION_RANGE))
#: The yaw disagreement (rad, 2.9°) that counts as much as ``CHECK_LENGTH`` (1 cm) of
#: position in :meth:`NominalCheck.distance`: fitted as a free scale on two validation
#: draws it came out 0.058 and 0.049 rad (held-out NLL 0.04–0.13 nats better than
#: position alone).
CHECK_YAW = 0.05


class NominalCheck:
    """An independent check of a learned prediction: the query's push rolled out once for
    the shot's reconstructed shape under the nominal physics (friction
    :data:`CHECK_FRICTION`, the reconstruction's own depth, mass 0.5 kg), 5–10 ms at the
    physics predictor's step. :meth:`distance` says how far (m, in the plane) a
    prediction's best final pose lies from it; the improved learned predictors widen
    their density by it (``DensityCalibration.check_inflation``)."""

    def __init__(self, physics: PhysicsPredictor | None = None) -> None:
        self.physics = physics or PhysicsPredictor(ensembles_kept=CHECK_ENSEMBLES_KEPT)

    def is_round(self, query: PushQuery) -> bool | None:
        """Does the shot reconstruct as a cylinder? None where it does not reconstruct (as
        :func:`~pioneer_push_predictor.predictors.learned.shot_is_round`, from the same
        reconstruction the check simulates)."""
        try:
            return self.physics.reconstruct(query).radius is not None
        except PredictorError:
            return None

    def final(self, query: PushQuery) -> FloatArray | None:
        """The tracked frame's final world pose ``(7,)`` under the check, None where the
        shot does not reconstruct, the rollout fails or the object topples."""
        try:
            rec = self.physics.reconstruct(query)
            finals, stable = self.physics.rollout(
                query, rec, 1.0, [HiddenParams.nominal(CHECK_FRICTION)]
            )
        except (PredictorError, SimError, SimulationError):
            return None
        return finals[0] if bool(stable[0]) and np.isfinite(finals[0]).all() else None

    def distance(self, query: PushQuery, prediction: PushPrediction) -> float | None:
        """How far ``prediction``'s best final pose lies from the check's final pose of the
        same start (:meth:`final`): ``√(d_xy² + (CHECK_LENGTH · d_yaw / CHECK_YAW)²)`` (m;
        :data:`CHECK_YAW` of yaw counts as ``CHECK_LENGTH``), None without a check."""
        final = self.final(query)
        if final is None or not len(prediction):
            return None
        b = np.asarray(query.features.object_pose, dtype=np.float64)
        moved = compose(compose(final, inverse(b)), prediction.initial_object_pose)
        best = prediction.object_poses[0]
        d_xy = float(np.linalg.norm(moved[:2] - best[:2]))
        d_yaw = float(wrap_angle(yaw_from_quat(moved[3:]) - yaw_from_quat(best[3:])))
        return float(np.hypot(d_xy, CHECK_LENGTH * d_yaw / CHECK_YAW))


def prediction_from_planar(
    query: PushQuery,
    start: FloatArray,
    finals: FloatArray,
    density: PlanarMixture,
    keep: int | None,
    t0: float,
    notes: dict[str, str],
    spread: PlanarMixture | None = None,
    tail: tuple[float, float] = (0.0, 1.0),
    centring: float = 0.0,
) -> PushPrediction:
    """A :class:`PushPrediction` of the ``keep`` likeliest of ``finals`` ``(N, 7)`` (world
    poses of the tracked frame ``start``) under ``density`` (kernels on the finals), with
    covariances matching ``spread``'s (default ``density``'s) and the density ``tail``
    ``(weight, variance factor)``; with ``centring`` > 0 the kept poses are moved that
    share of the way to the density's mean (:func:`centred_density`)."""
    if centring > 0.0:
        centres, ll, covs = centred_density(density, keep, centring, spread)
        poses = poses_at_planar(start, centres)
    else:
        order, ll, covs = kept_density(density, keep, spread)
        poses = finals[order]
    assert query.robot_pose is not None  # set in PushQuery.__post_init__
    return PushPrediction(
        poses,
        ll,
        relative(start, poses),
        query.link,
        query.link_pose,
        query.robot_pose,
        start.copy(),
        np.full(7, np.nan),
        np.zeros((0, 7)),
        query.action,
        time.perf_counter() - t0,
        covariances=covs,
        notes=notes,
        density_tail=tail,
    )


def physics_settings(resources: PredictorResources, **overrides) -> PhysicsSettings:
    """The settings a registry factory gives a physics ensemble: ``overrides`` on the
    defaults, with the threads and (if set) the ensemble size and the prior of
    ``resources`` (a world file's hidden ranges; :class:`PredictorError` if it cannot be
    read)."""
    settings = PhysicsSettings(threads=resources.sim_threads, **overrides)
    if resources.sim_members is not None:
        settings = replace(settings, members=resources.sim_members)
    if resources.sim_prior:
        settings = replace(settings, prior=prior_of(resources.sim_prior))
    return settings


def prior_of(world: str) -> PerturbationRanges:
    """The hidden-physics ranges of ``world`` (``perturbed`` or a world file) as a physics
    prior; :class:`PredictorError` for the nominal world (it draws no such ranges) and for
    a world that cannot be read."""
    try:
        physics = resolve_world(world)
    except SimError as err:
        msg = f"physics prior: {err}"
        raise PredictorError(msg) from err
    if physics.kind is WorldKind.NOMINAL:
        msg = "physics prior: the nominal world has no hidden-physics ranges; give a world file"
        raise PredictorError(msg)
    return physics.ranges


def _physics(**overrides):
    def factory(resources: PredictorResources) -> PhysicsPredictor:
        return PhysicsPredictor(physics_settings(resources, **overrides))

    return factory


PHYSICS = register(
    PredictorSpec(
        "physics",
        "Physics",
        Family.PHYSICS,
        _physics(),
        frozenset(),
        "a prism reconstructed from the shot's features, simulated for an ensemble of "
        "plausible masses, frictions and centres of mass (no CAD, no training)",
        rank=40,
    )
)
PHYSICS_SHOT = register(
    PredictorSpec(
        "physics_shot",
        "Physics (points + camera)",
        Family.PHYSICS,
        _physics(use_points=True, use_camera=True),
        frozenset(),
        "physics, also using the shot's raw points and the camera pose (not on the wire)",
        rank=41,
    )
)

__all__ = [
    "CHECK_FRICTION",
    "CHECK_YAW",
    "PHYSICS",
    "PHYSICS_MEMBERS",
    "PHYSICS_PRIOR",
    "PHYSICS_SHOT",
    "NominalCheck",
    "PhysicsEnsemble",
    "PhysicsPredictor",
    "PhysicsSettings",
    "centred_density",
    "kept_density",
    "kernel_density",
    "lift_planar",
    "physics_settings",
    "planar_poses",
    "poses_at_planar",
    "prediction_from_planar",
]
