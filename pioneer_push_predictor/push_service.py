"""What ``predictor_node`` does, without ROS (pure core).

:class:`PushService` keeps the latest object (its surface features and when they were
seen) and answers checked :class:`~pioneer_push_predictor.push_request.PushRequest` s
with one of the predictors it serves (:meth:`PushService.available_predictors`), and
gives the query poses of both links for the current object. Every refusal raises
:class:`~pioneer_push_predictor.push_request.RequestError` and every failure
:class:`PredictionError`; both carry a :class:`~pioneer_push_predictor.push_request.Status`
and a message that tells the caller what to change. It is thread-safe: one lock
serialises the predictor (its query densities are cached per object), another guards the
latest features, so a new object can be stored while a prediction runs.

An answer (:class:`ServiceAnswer`) holds, beside the predictor's own record,

- the object's rigid motion in odom per prediction (``final = W ∘ initial`` for every
  pose attached to the object), and the final poses of the caller's own object frame
  when the request gave one (else of the frame estimated from the shot);
- a 6×6 covariance per prediction (:func:`pose_covariances`);
- a start pose the robot can take: the contact's base pose moved back along the push
  direction until the robot is ``start_standoff`` clear of the seen points
  (:func:`start_pose_with_standoff`).

The object's pose is not on ``/surface_features``: :func:`features_from_arrays` estimates
it from the feature positions (centroid and principal axes), which is what a client
that only sees the wire would compute too.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.features import FeaturesError, SurfaceFeatures, estimate_object_pose
from pioneer_push_predictor.geometry import compose, inverse, make_pose, yaw_from_quat
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.learning import (
    Action,
    BaselinePredictor,
    LearningError,
    MotionKind,
    NoContactError,
    PushPrediction,
    PushPredictor,
    QueryPoses,
    QuerySettings,
    collides_with_object,
    find_motion_model,
    object_displacement,
    paper_models,
)
from pioneer_push_predictor.learning.calibration import tail_spread
from pioneer_push_predictor.predictors import PushQuery
from pioneer_push_predictor.predictors.learned import (
    FlatCurved,
    ProductOfExperts,
    improved,
    improved_predictors,
)
from pioneer_push_predictor.push_request import PushRequest, RequestError, Status

if TYPE_CHECKING:
    from pioneer_push_predictor.predictors import Predictor
from pioneer_push_predictor.robot import (
    Link,
    base_pose_from_link,
    bumper_reach_note,
    distance_to_link_face,
    link_pose_from_base,
)

#: Feature positions (m, odom) and curvature descriptors beyond these are refused: no
#: object the robot can push is that far away or that sharp, and the densities' squared
#: distances would overflow.
MAX_FEATURE_COORDINATE = 1e5
MAX_FEATURE_CURVATURE = 1e4
#: Links whose query poses are published (the model's ``side`` is the left side link).
QUERY_LINKS = (Link.FRONT, Link.SIDE)
#: Standard deviations given to the parts of a pose the planar predictors do not predict
#: (they keep the object's height and tilt): z (m), and roll and pitch (rad).
PLANAR_Z_STD = 0.002
PLANAR_TILT_STD = math.radians(0.5)
#: Step (m) of the search for the start pose's back-off.
BACKOFF_STEP = 0.0005
#: Back-offs tested at a time by :func:`start_pose_with_standoff`.
BACKOFF_BLOCK = 24
#: Start poses kept per object (by link pose; the oldest dropped first).
START_POSE_MEMO = 64
#: Largest ensemble of the physics and hybrid predictors a service may be configured with
#: (each member costs one rollout per request).
MAX_PHYSICS_MEMBERS = 128


class PredictionError(RuntimeError):
    """The service could not answer a valid request; the message says why, ``status``
    which kind of failure it is (default :attr:`Status.FAILED`)."""

    def __init__(self, message: str, status: Status = Status.FAILED) -> None:
        super().__init__(message)
        self.status = Status(status)


class PredictorKind(Enum):
    """How a served predictor answers."""

    PRODUCT_OF_EXPERTS = "poe"  # the paper's RO+kOE (the service's own PushPredictor)
    LEARNED = "learned"  # the improved RO+kOE (contexts, density; the model's curved set)
    BASELINE = "baseline"  # the paper's baseline on the estimated object pose
    #: a predictor of the registry (pioneer_push_predictor.predictors) built on the model
    REGISTRY = "registry"


@dataclass(frozen=True)
class PredictorChoice:
    """A predictor the service serves: its name, kind and environment experts."""

    name: str
    kind: PredictorKind
    env_contacts: int = 0


#: The predictors the service serves by name (with a model loaded).
PREDICTORS: dict[str, PredictorChoice] = {
    "ro": PredictorChoice("ro", PredictorKind.LEARNED, 0),
    "ro3oe": PredictorChoice("ro3oe", PredictorKind.LEARNED, 3),
    "ro5oe": PredictorChoice("ro5oe", PredictorKind.LEARNED, 5),
    "ro_paper": PredictorChoice("ro_paper", PredictorKind.PRODUCT_OF_EXPERTS, 0),
    "ro3oe_paper": PredictorChoice("ro3oe_paper", PredictorKind.PRODUCT_OF_EXPERTS, 3),
    "ro5oe_paper": PredictorChoice("ro5oe_paper", PredictorKind.PRODUCT_OF_EXPERTS, 5),
    "baseline": PredictorChoice("baseline", PredictorKind.BASELINE, 0),
    "physics": PredictorChoice("physics", PredictorKind.REGISTRY, 0),
    "hybrid": PredictorChoice("hybrid", PredictorKind.REGISTRY, 3),
}


def poe_name(env_contacts: int) -> str:
    """``ro`` for 0 environment experts, ``ro<k>oe`` for ``k``."""
    return "ro" if env_contacts == 0 else f"ro{env_contacts}oe"


@dataclass(frozen=True)
class ServiceSettings:
    """Node-side checks and choices.

    ``stale_after`` (s, 0 = never stale): the newest object must be younger than this;
    ``max_link_distance`` (m): a given link pose's contact face must be this close to the
    object's nearest feature (the model predicts pushes that start in contact); ``seed``:
    each prediction draws from a generator seeded with it, so the same request on the same
    object gives the same answer; ``default_predictor``: the predictor of requests that
    name none ("" = the learned predictor with the request's ``num_env_contacts``);
    ``start_standoff`` (m): the returned start pose keeps the robot's footprint this far
    from every seen point of the object; ``max_start_backoff`` (m): how far behind the
    contact the start pose may be; ``max_object_pose_distance`` (m): a caller's own
    object pose must lie this close to the centre of the object seen; ``physics_threads``:
    threads of the physics and hybrid predictors' rollouts (1 = one core; more cut their
    wall time where cores are free, predictions unchanged); ``physics_members``: their
    ensemble size (0 = the predictor's default; fewer answer sooner with a less sharp
    density, docs/physics_predictor.md); ``physics_prior``: a world file whose hidden-physics
    ranges their ensembles draw from ("" = the perturbed world's, docs/perturbed_world.md).
    """

    stale_after: float = 10.0
    max_link_distance: float = 0.05
    seed: int = 0
    default_predictor: str = ""
    start_standoff: float = 0.01
    max_start_backoff: float = 0.05
    max_object_pose_distance: float = 0.3
    physics_threads: int = 1
    physics_members: int = 0
    physics_prior: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.stale_after) and self.stale_after >= 0.0):
            msg = f"stale_after must be >= 0 s (0: never stale), got {self.stale_after}"
            raise ValueError(msg)
        for name in ("max_link_distance", "max_start_backoff", "max_object_pose_distance"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                msg = f"{name} must be > 0 m, got {value}"
                raise ValueError(msg)
        if not (math.isfinite(self.start_standoff) and self.start_standoff >= 0.0):
            msg = f"start_standoff must be >= 0 m, got {self.start_standoff}"
            raise ValueError(msg)
        if self.start_standoff >= self.max_start_backoff:
            msg = (
                f"start_standoff ({self.start_standoff:g} m) must be below max_start_backoff "
                f"({self.max_start_backoff:g} m)"
            )
            raise ValueError(msg)
        if self.seed < 0:
            msg = f"seed must be >= 0, got {self.seed}"
            raise ValueError(msg)
        if self.physics_threads < 1:
            msg = f"physics_threads must be >= 1, got {self.physics_threads}"
            raise ValueError(msg)
        if not 0 <= self.physics_members <= MAX_PHYSICS_MEMBERS:
            msg = (
                f"physics_members must be 0 (the default) to {MAX_PHYSICS_MEMBERS}, got "
                f"{self.physics_members}"
            )
            raise ValueError(msg)
        if self.physics_prior:
            from pioneer_push_predictor.predictors import PredictorError
            from pioneer_push_predictor.predictors.physics import prior_of

            try:
                prior_of(self.physics_prior)
            except PredictorError as err:
                raise ValueError(str(err)) from err
        if self.default_predictor and self.default_predictor not in PREDICTORS:
            msg = (
                f"default_predictor must be '' or one of {', '.join(PREDICTORS)}, got "
                f"{self.default_predictor!r}"
            )
            raise ValueError(msg)


def features_from_arrays(
    poses: ArrayLike, curvatures: ArrayLike, stamp: float = 0.0
) -> SurfaceFeatures:
    """:class:`SurfaceFeatures` of ``/surface_features`` rows: poses ``(N, 7)`` (odom),
    curvatures ``(N, 2)``. The object pose is estimated from the feature positions, which
    also stand in for the object's points (collision checks)."""
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 7)
    curvatures = np.asarray(curvatures, dtype=np.float64).reshape(-1, 2)
    if not (np.isfinite(poses).all() and np.isfinite(curvatures).all()):
        msg = "surface features hold non-finite values"
        raise FeaturesError(msg)
    if len(poses) and np.abs(poses[:, :3]).max() > MAX_FEATURE_COORDINATE:
        msg = (
            f"surface features lie {np.abs(poses[:, :3]).max():.3g} m from the odom origin, "
            f"beyond {MAX_FEATURE_COORDINATE:g} m: not an object in front of the robot"
        )
        raise FeaturesError(msg)
    if len(curvatures) and np.abs(curvatures).max() > MAX_FEATURE_CURVATURE:
        msg = (
            f"surface features hold a curvature descriptor of {np.abs(curvatures).max():.3g}, "
            f"beyond {MAX_FEATURE_CURVATURE:g}: not a surface the estimator produces"
        )
        raise FeaturesError(msg)
    norms = np.linalg.norm(poses[:, 3:], axis=1, keepdims=True)
    if len(poses) and norms.min() < 0.5:
        msg = "surface features hold orientations that are not unit quaternions"
        raise FeaturesError(msg)
    poses = np.concatenate([poses[:, :3], poses[:, 3:] / norms], axis=1)
    positions = poses[:, :3].copy()
    return SurfaceFeatures(poses, curvatures, estimate_object_pose(positions), positions, stamp)


def start_pose_with_standoff(
    link_pose: ArrayLike,
    link: Link,
    points: ArrayLike,
    standoff: float,
    max_backoff: float,
    step: float = BACKOFF_STEP,
) -> tuple[FloatArray, float]:
    """The base pose ``(7,)`` to start a push from, and its back-off (m).

    The base pose of ``link`` at ``link_pose`` is moved back along its own x axis (the
    push direction) in ``step`` s until the robot's footprint (body and bumper plates),
    grown by ``standoff``, holds none of the object's ``points`` ``(M, 3)`` (odom; all of
    them are used). :class:`PredictionError` (``NO_FEASIBLE_CONTACT``) when that needs
    more than ``max_backoff``.
    """
    base = base_pose_from_link(link_pose, link)
    backs = np.arange(0.0, max_backoff + 0.5 * step, step)
    starts = compose(base[None], make_pose(np.stack([-backs, 0 * backs, 0 * backs], axis=1)))
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    grown = QuerySettings(collision_tolerance=-standoff, max_collision_points=max(len(pts), 1))
    links = link_pose_from_base(starts, link)
    free = np.zeros(0, dtype=np.int64)
    # The nearest free back-off wins: test the back-offs in blocks, nearest first, and stop
    # at the first block that has one (each pose's test is independent of the others).
    for lo in range(0, len(backs), BACKOFF_BLOCK):
        hit = collides_with_object(links[lo : lo + BACKOFF_BLOCK], link, pts, grown)
        free = lo + np.flatnonzero(~hit)
        if len(free):
            break
    if len(free) == 0:
        msg = (
            f"no start pose within {max_backoff:g} m behind the {link.value} link's contact "
            f"keeps the robot {standoff:g} m clear of the object seen"
        )
        raise PredictionError(msg, Status.NO_FEASIBLE_CONTACT)
    i = int(free[0])
    return starts[i], float(backs[i])


def pose_covariances(
    planar: FloatArray | None, finals: FloatArray, offset: FloatArray | None = None
) -> FloatArray:
    """``(N, 6, 6)`` covariances of ``(x, y, z, roll, pitch, yaw)`` (odom; REP 103 order,
    as ``geometry_msgs/PoseWithCovariance``) of ``N`` predicted final poses.

    ``planar``: ``(N, 3, 3)`` covariances of the predicted frame's final ``(x, y, yaw)``,
    or None when the predictor gives none: then every matrix is all zeros, the ROS
    convention for "covariance unknown". z, roll and pitch, which the planar predictors do
    not predict, get the fixed variances ``PLANAR_Z_STD²`` and ``PLANAR_TILT_STD²``.
    ``finals`` ``(N, 7)``: the predicted frame's final poses; ``offset`` ``(7,)``: the
    caller's frame relative to the predicted one (``predicted⁻¹ ∘ caller's``), whose
    covariance is then propagated to first order (a lever arm turns yaw variance into
    position variance).
    """
    n = len(finals)
    out = np.zeros((n, 6, 6))
    if planar is None:
        return out
    planar = np.asarray(planar, dtype=np.float64).reshape(n, 3, 3)
    if offset is not None:
        yaw = yaw_from_quat(finals[:, 3:])
        c, s = np.cos(yaw), np.sin(yaw)
        tx, ty = float(offset[0]), float(offset[1])
        jac = np.tile(np.eye(3), (n, 1, 1))
        jac[:, 0, 2] = -s * tx - c * ty
        jac[:, 1, 2] = c * tx - s * ty
        planar = jac @ planar @ jac.transpose(0, 2, 1)
    idx = np.array([0, 1, 5])
    out[:, idx[:, None], idx[None, :]] = planar
    out[:, 2, 2] = PLANAR_Z_STD**2
    out[:, 3, 3] = out[:, 4, 4] = PLANAR_TILT_STD**2
    return out


@dataclass(frozen=True)
class ObjectSeen:
    """The latest object: its features, the clock time (s) they arrived, a running number
    (1 for the first object), and ``tag``: whatever the caller attached (the node keeps the
    source message's header there)."""

    features: SurfaceFeatures
    received: float
    number: int
    tag: object = None


@dataclass(frozen=True)
class ServiceAnswer:
    """One answered request; poses ``(7,)``/``(N, 7)`` in odom, best first.

    ``prediction``: the predictor's record (poses of the frame estimated from the shot);
    ``predictor``: the name used; ``object_pose``: the initial pose of the frame the
    answer is about (the caller's, or the estimate); ``object_poses``: that frame's final
    poses; ``motions``: the rigid world motions ``W`` (``final = W ∘ initial``);
    ``covariances`` ``(N, 6, 6)``; ``robot_pose``: where the robot starts (``backoff`` m
    behind the contact's base pose ``prediction.robot_pose``).
    """

    seen: ObjectSeen
    prediction: PushPrediction
    predictor: str
    object_pose: FloatArray
    object_poses: FloatArray
    motions: FloatArray
    covariances: FloatArray
    robot_pose: FloatArray
    backoff: float

    @property
    def link(self) -> Link:
        return self.prediction.link

    @property
    def link_pose(self) -> FloatArray:
        return self.prediction.link_pose

    def __len__(self) -> int:
        return len(self.object_poses)


class _Held:
    """Releases an already acquired lock at the end of a ``with`` block."""

    def __init__(self, lock: threading.Lock) -> None:
        self._lock = lock

    def __enter__(self) -> None:
        return None

    def __exit__(self, *_exc) -> None:
        self._lock.release()


class PushService:
    """Latest object + predictor → answers (see the module docstring)."""

    def __init__(
        self, predictor: PushPredictor | None, settings: ServiceSettings | None = None,
        no_model_reason: str = "no model loaded",
    ) -> None:  # fmt: skip
        self._predictor = predictor
        self._no_model_reason = no_model_reason
        self.settings = settings or ServiceSettings()
        self._object: ObjectSeen | None = None
        self._objects_seen = 0
        self._object_lock = threading.Lock()
        self._predict_lock = threading.Lock()
        #: Predictions waiting for ``_predict_lock`` (query poses give way to them).
        self._waiting = 0
        self._waiting_lock = threading.Lock()
        self._registry: dict[tuple[str, int, int, int, str], Predictor] = {}
        self._improved_searches: tuple[int, tuple[PushPredictor, ...]] | None = None
        #: The improved RO+kOE by k, on the searches they were built on.
        self._improved_products: tuple[object, dict[int, ProductOfExperts | FlatCurved]]
        self._improved_products = (None, {})
        #: Start poses of the current object (its number, then by link pose).
        self._start_poses: tuple[int, dict[tuple, tuple[FloatArray, float]]] = (0, {})

    # ------------------------------------------------------------------ state

    @property
    def predictions_waiting(self) -> int:
        """Predictions waiting for the predictor right now: work that can wait (publishing
        query poses) should give way while this is > 0."""
        with self._waiting_lock:
            return self._waiting

    @property
    def has_model(self) -> bool:
        return self._predictor is not None

    @property
    def no_model_reason(self) -> str:
        return self._no_model_reason

    def available_predictors(self) -> tuple[str, ...]:
        """Names a request may give in ``predictor`` (none without a model)."""
        return tuple(PREDICTORS) if self._predictor is not None else ()

    def prepare(self) -> float:
        """Do the loaded model's one-time work before the first request, so that it does
        not land on a caller: the improved predictors' searches and every motion model's
        familiarity reference (:meth:`PushModel.prepare`; ≈ 1.3 s for a model with
        action-conditioned motion models, which the first request of an untrained action
        paid before). Returns the seconds it took (0 without a model)."""
        t0 = time.perf_counter()
        with self._predict_lock:
            predictor = self._predictor
            if predictor is None:
                return 0.0
            predictor.model.prepare()
            for search in self._improved(predictor):
                search.model.prepare()
        return time.perf_counter() - t0

    def set_predictor(self, predictor: PushPredictor | None, no_model_reason: str = "") -> None:
        """Swap the predictor (waits for a running prediction to finish)."""
        with self._predict_lock:
            self._predictor = predictor
            self._no_model_reason = no_model_reason or "no model loaded"

    def set_features(
        self, features: SurfaceFeatures, received: float, tag: object = None
    ) -> ObjectSeen:
        """Make ``features`` the current object (``received``: clock seconds)."""
        with self._object_lock:
            self._objects_seen += 1
            self._object = ObjectSeen(features, float(received), self._objects_seen, tag)
            return self._object

    @property
    def latest(self) -> ObjectSeen | None:
        with self._object_lock:
            return self._object

    # ------------------------------------------------------------------ answers

    def current_object(self, now: float) -> ObjectSeen:
        """The object to push; :class:`RequestError` (``NO_OBJECT``, ``STALE_OBJECT``) when
        none was seen or it is stale.

        Age is ``now`` minus the features' source stamp (the cloud's), so a camera that
        stopped is noticed even if features were re-sent.
        """
        seen = self.latest
        if seen is None:
            msg = (
                "no object seen yet on /surface_features: is pointcloud_node running and the "
                "object in the camera's view?"
            )
            raise RequestError(msg, Status.NO_OBJECT)
        age = now - seen.features.stamp
        limit = self.settings.stale_after
        if limit > 0.0 and age > limit:
            msg = (
                f"the latest object was seen {age:.1f} s ago, more than stale_after = {limit:g} s:"
                " check that the camera and pointcloud_node are running and the object is in "
                "view (or raise the predictor's stale_after parameter)"
            )
            raise RequestError(msg, Status.STALE_OBJECT)
        return seen

    def query_poses(self, seen: ObjectSeen, n: int) -> dict[Link, QueryPoses]:
        """The ``n`` best query poses of each link on ``seen``, best first. A link with no
        feasible pose is left out; :class:`PredictionError` when no link has one."""
        out = self._query_poses(seen, n, give_way=False)
        assert out is not None  # only a query that gives way stops early
        return out

    def query_poses_giving_way(self, seen: ObjectSeen, n: int) -> dict[Link, QueryPoses] | None:
        """:meth:`query_poses`, link by link, giving way to predictions: None when one
        was waiting before a link (the links done so far stay cached; call again)."""
        return self._query_poses(seen, n, give_way=True)

    def _query_poses(
        self, seen: ObjectSeen, n: int, give_way: bool
    ) -> dict[Link, QueryPoses] | None:
        predictor = self._require_predictor()
        out, errors = {}, []
        for link in QUERY_LINKS:
            if link not in predictor.model.contact_models:
                continue
            if give_way and self.predictions_waiting:
                return None
            with self._predict_lock:
                try:
                    out[link] = predictor.query_poses(seen.features, link, n)
                except LearningError as err:
                    errors.append(str(err))
        if not out:
            msg = "; ".join(errors) or "the model has no link contact model"
            raise PredictionError(msg, Status.NO_FEASIBLE_CONTACT)
        return out

    def choose_predictor(self, request: PushRequest) -> PredictorChoice:
        """The predictor that answers ``request``; :class:`RequestError` (``BAD_REQUEST``)
        for an unknown name or an environment-expert count that contradicts it."""
        name = request.predictor or self.settings.default_predictor
        k = request.num_env_contacts
        if not name:
            return PredictorChoice(poe_name(k), PredictorKind.LEARNED, k)
        choice = PREDICTORS.get(name)
        if choice is None:
            msg = (
                f"unknown predictor {name!r}: this node serves "
                f"{', '.join(self.available_predictors())} ('' for its default)"
            )
            raise RequestError(msg)
        if k not in (0, choice.env_contacts):
            allowed = "0" if choice.env_contacts == 0 else f"0 or {choice.env_contacts}"
            msg = (
                f"num_env_contacts {k} contradicts predictor {name!r} "
                f"({choice.env_contacts} environment contacts): send {allowed}, "
                "or name another predictor"
            )
            raise RequestError(msg)
        return choice

    def predict(self, request: PushRequest, now: float) -> ServiceAnswer:
        """Answer ``request`` on the current object: RequestError / PredictionError."""
        predictor = self._require_predictor()
        seen = self.current_object(now)
        choice = self.choose_predictor(request)
        features = seen.features
        estimate = features.object_pose
        if request.object_pose is not None:
            self._check_object_pose(request.object_pose, estimate)
        action = Action(request.linear_x, request.angular_z, request.duration)
        with self._waiting_lock:
            self._waiting += 1
        try:
            self._predict_lock.acquire()
        finally:
            with self._waiting_lock:
                self._waiting -= 1
        with _Held(self._predict_lock):
            links = self._links_for(predictor, request, choice, action)
            link, link_pose = self._contact(predictor, request, links, features)
            robot_pose, backoff = self._start_pose(seen, link, link_pose)
            self._check_reaches(link, backoff, action)
            try:
                if choice.kind is PredictorKind.BASELINE:
                    prediction = BaselinePredictor().predict(
                        action, link=link, link_pose=link_pose, true_object_pose=estimate
                    )
                elif choice.kind is PredictorKind.LEARNED:
                    query = PushQuery(
                        features, link, link_pose, action, robot_pose=robot_pose,
                        num_predictions=request.num_predictions or None,
                    )  # fmt: skip
                    prediction = self._improved_product(predictor, choice.env_contacts).predict(
                        query, np.random.default_rng(self.settings.seed)
                    )
                elif choice.kind is PredictorKind.REGISTRY:
                    prediction = self._from_registry(
                        choice.name, predictor, features, link, link_pose, robot_pose, action,
                        request.num_predictions or None,
                    )  # fmt: skip
                else:
                    prediction = predictor.predict(
                        features, action, link=link, link_pose=link_pose,
                        num_env_contacts=choice.env_contacts,
                        num_predictions=request.num_predictions,
                        rng=np.random.default_rng(self.settings.seed),
                    )  # fmt: skip
            except NoContactError as err:
                msg = f"no contact for this request on the object seen: {err}"
                raise PredictionError(msg, Status.NO_FEASIBLE_CONTACT) from err
            except LearningError as err:
                msg = f"the predictor cannot answer this request: {err}"
                raise PredictionError(msg) from err
        motions = object_displacement(prediction)
        own = request.object_pose
        initial = estimate if own is None else own
        finals = compose(motions, initial[None]) if own is not None else prediction.object_poses
        planar = getattr(prediction, "covariances", None)
        if planar is not None:
            # One matrix per prediction: the covariance of its core and tail together.
            planar = tail_spread(getattr(prediction, "density_tail", (0.0, 1.0))) * planar
        offset = None if own is None else compose(inverse(estimate), own)
        covariances = pose_covariances(planar, prediction.object_poses, offset)
        return ServiceAnswer(
            seen, prediction, choice.name, initial.copy(), finals, motions, covariances,
            robot_pose, backoff,
        )  # fmt: skip

    def _start_pose(
        self, seen: ObjectSeen, link: Link, link_pose: FloatArray
    ) -> tuple[FloatArray, float]:
        """:func:`start_pose_with_standoff` on ``seen``, once per object, link pose and
        settings (requests on one shot mostly push from the same query poses)."""
        settings = self.settings
        key = (link, np.asarray(link_pose, dtype=np.float64).tobytes(),
               settings.start_standoff, settings.max_start_backoff)  # fmt: skip
        if self._start_poses[0] != seen.number:
            self._start_poses = (seen.number, {})
        kept = self._start_poses[1]
        if key not in kept:
            if len(kept) >= START_POSE_MEMO:
                del kept[next(iter(kept))]
            kept[key] = start_pose_with_standoff(
                link_pose, link, seen.features.positions, settings.start_standoff,
                settings.max_start_backoff,
            )  # fmt: skip
        pose, backoff = kept[key]
        return pose.copy(), backoff

    def _improved(self, predictor: PushPredictor) -> tuple[PushPredictor, ...]:
        """The improved predictors' searches on ``predictor``'s model (built once per
        model; the first shares ``predictor``'s per-shot cache)."""
        key = id(predictor.model)
        if self._improved_searches is None or self._improved_searches[0] != key:
            searches = improved_predictors(predictor.model, predictor.budget, predictor)
            self._improved_searches = (key, searches)
        return self._improved_searches[1]

    def _improved_product(
        self, predictor: PushPredictor, env_contacts: int
    ) -> ProductOfExperts | FlatCurved:
        """The improved RO+kOE on ``predictor``'s model, built once per model and ``k`` (a
        flat + curved pair keeps its model selector's per-set fits)."""
        searches = self._improved(predictor)
        kept = self._improved_products
        if kept[0] is not searches:
            kept = self._improved_products = (searches, {})
        if env_contacts not in kept[1]:
            kept[1][env_contacts] = improved(searches, env_contacts)
        return kept[1][env_contacts]

    def _from_registry(
        self, name: str, predictor: PushPredictor, features: SurfaceFeatures, link: Link,
        link_pose: FloatArray, robot_pose: FloatArray, action: Action, keep: int | None,
    ) -> PushPrediction:  # fmt: skip
        """A registry predictor's answer (built once per model); its failures come out as
        :class:`PredictionError`."""
        from pioneer_push_predictor.predictors import (
            PredictorError,
            PredictorResources,
            PushQuery,
            build_predictor,
        )

        # Keyed by the settings they are built with, too: a node's parameter change of the
        # physics threads or ensemble size takes effect on the next request.
        key = (name, id(predictor.model), self.settings.physics_threads,
               self.settings.physics_members, self.settings.physics_prior)  # fmt: skip
        if key not in self._registry:
            resources = PredictorResources(
                model=predictor.model,
                budget=predictor.budget,
                sim_threads=self.settings.physics_threads,
                sim_members=self.settings.physics_members or None,
                sim_prior=self.settings.physics_prior,
            )
            self._registry[key] = build_predictor(name, resources)
        query = PushQuery(
            features, link, link_pose, action, robot_pose=robot_pose, num_predictions=keep
        )
        try:
            return self._registry[key].predict(query, np.random.default_rng(self.settings.seed))
        except PredictorError as err:
            msg = f"the {name} predictor cannot answer this request: {err}"
            raise PredictionError(msg) from err

    # ------------------------------------------------------------------ checks

    def _require_predictor(self) -> PushPredictor:
        predictor = self._predictor
        if predictor is None:
            raise PredictionError(self._no_model_reason, Status.NO_MODEL)
        return predictor

    def _check_object_pose(self, own: FloatArray, estimate: FloatArray) -> None:
        gap = float(np.linalg.norm(own[:2] - estimate[:2]))
        limit = self.settings.max_object_pose_distance
        if gap > limit:
            msg = (
                f"object_pose is {gap:.3f} m from the centre of the object seen, more than "
                f"max_object_pose_distance = {limit:g} m: give the object's pose in odom"
            )
            raise RequestError(msg)

    @staticmethod
    def _links_for(
        predictor: PushPredictor, request: PushRequest, choice: PredictorChoice, action: Action
    ) -> list[Link]:
        """The links that may push: the request's, or every link with a contact model; for
        the learned predictor only those with motion models for ``action`` — the paper's
        predictors only the discrete models of the trained actions
        (:class:`PredictionError` ``UNKNOWN_ACTION`` when none has)."""
        model = predictor.model
        links = [request.link] if request.link is not None else list(model.contact_models)
        if choice.kind in (PredictorKind.BASELINE, PredictorKind.REGISTRY):
            return links  # the physics ensemble simulates any command
        motion_models = model.motion_models
        if choice.kind is PredictorKind.PRODUCT_OF_EXPERTS:
            motion_models = paper_models(motion_models)
        kinds = tuple(MotionKind) if choice.env_contacts else (MotionKind.ROBOT,)
        known, reasons = [], []
        for link in links:
            try:
                for kind in kinds:
                    find_motion_model(motion_models, link, action, kind)
            except LearningError as err:
                reasons.append(str(err))
                continue
            known.append(link)
        if not known:
            msg = f"{choice.name} has no motion model for this push: " + "; ".join(reasons)
            raise PredictionError(msg, Status.UNKNOWN_ACTION)
        return known

    def _contact(
        self, predictor: PushPredictor, request: PushRequest, links: list[Link],
        features: SurfaceFeatures,
    ) -> tuple[Link, FloatArray]:  # fmt: skip
        """The link and its contact pose: the request's, or the best query pose over
        ``links`` (:class:`PredictionError` ``NO_FEASIBLE_CONTACT`` when none has one)."""
        if request.link_pose is not None:
            assert request.link is not None  # validate_request guarantees it
            self._check_link_pose(request.link, request.link_pose, features)
            return request.link, request.link_pose
        found, reasons = [], []
        for link in links:
            if link not in predictor.model.contact_models:
                reasons.append(f"the model has no contact model for the {link.value} link")
                continue
            try:
                found.append(predictor.query_poses(features, link, 1))
            except LearningError as err:
                reasons.append(f"{link.value}: {err}")
        if not found:
            msg = "no link has a query pose on this object (" + "; ".join(reasons) + ")"
            note = bumper_reach_note(float(features.positions[:, 2].max(initial=0.0)))
            raise PredictionError(f"{msg}: {note}" if note else msg, Status.NO_FEASIBLE_CONTACT)
        best = max(found, key=lambda q: q.log_q[0])
        return best.link, best.link_poses[0]

    def _check_link_pose(self, link: Link, pose: FloatArray, features: SurfaceFeatures) -> None:
        if collides_with_object(pose, link, features.positions)[0]:
            msg = (
                f"the robot cannot take this link_pose: with its {link.value} link there, the "
                "robot overlaps the object; move the link back along its x axis until its face "
                "just touches the object"
            )
            raise RequestError(msg, Status.NO_FEASIBLE_CONTACT)
        gap = float(distance_to_link_face(features.positions, pose, link).min())
        if gap > self.settings.max_link_distance:
            msg = (
                f"link_pose's contact face is {gap:.3f} m from the object, more than "
                f"max_link_distance = {self.settings.max_link_distance:g} m: the model predicts "
                "pushes that start in contact; put the link's face on the object"
            )
            raise RequestError(msg, Status.NO_FEASIBLE_CONTACT)

    @staticmethod
    def _check_reaches(link: Link, backoff: float, action: Action) -> None:
        """The push from the start pose must still reach the contact pose."""
        travel = action.linear_x * action.duration
        if backoff >= travel:
            msg = (
                f"the {link.value} link starts {backoff:.3f} m behind its contact, but the push "
                f"only drives {travel:.3f} m: it would never touch the object"
            )
            raise PredictionError(msg, Status.NO_FEASIBLE_CONTACT)
