"""What ``predictor_node`` does, without ROS (docs/interfaces.md; pure core).

:class:`PushService` keeps the latest object (its surface features and when they were
seen), answers checked :class:`~pioneer_push_predictor.push_request.PushRequest` s with a
:class:`~pioneer_push_predictor.learning.PushPredictor`, and gives the query poses of both
links for the current object. Every refusal raises
:class:`~pioneer_push_predictor.push_request.RequestError` whose message tells the caller
what to change; prediction failures of the learning core come out as
:class:`PredictionError`. It is thread-safe: one lock serialises the predictor (its query
density cache is per object), another guards the latest features, so a new object can
be stored while a prediction runs.

The object's pose is not on ``/surface_features``: :func:`features_from_arrays` estimates
it from the feature positions (paper §V-B: centroid and principal axes), which is what a
client that only sees the wire would compute too.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.features import FeaturesError, SurfaceFeatures, estimate_object_pose
from pioneer_push_predictor.learning import (
    DEFAULT_BUDGET,
    PAPER_BUDGET,
    LearningError,
    PredictorBudget,
    PushPrediction,
    PushPredictor,
    QueryPoses,
    collides_with_object,
)
from pioneer_push_predictor.push_request import PushRequest, RequestError
from pioneer_push_predictor.robot import Link, distance_to_link_face

#: Budget names accepted by the node's ``budget`` parameter.
BUDGETS: dict[str, PredictorBudget] = {"default": DEFAULT_BUDGET, "paper": PAPER_BUDGET}
#: Links whose query poses are published (the model's ``side`` is the left side link).
QUERY_LINKS = (Link.FRONT, Link.SIDE)


def shipped_model_path() -> Path:
    """Where the shipped model lives (``pioneer_push_predictor/data/models/default.npz``)."""
    from pioneer_push_predictor.training.model import default_model_path

    return default_model_path()


class PredictionError(RuntimeError):
    """The learning core could not answer a valid request; the message says why."""


@dataclass(frozen=True)
class ServiceSettings:
    """Node-side checks. ``stale_after`` (s, 0 = never stale): the newest object must be
    younger than this; ``max_link_distance`` (m): a given link pose's contact face must be
    this close to the object's nearest feature (the model predicts pushes that start in
    contact); ``seed``: each prediction draws from a generator seeded with it, so the same
    request on the same object gives the same answer."""

    stale_after: float = 10.0
    max_link_distance: float = 0.05
    seed: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.stale_after) and self.stale_after >= 0.0):
            msg = f"stale_after must be >= 0 s (0: never stale), got {self.stale_after}"
            raise ValueError(msg)
        if not (math.isfinite(self.max_link_distance) and self.max_link_distance > 0.0):
            msg = f"max_link_distance must be > 0 m, got {self.max_link_distance}"
            raise ValueError(msg)
        if self.seed < 0:
            msg = f"seed must be >= 0, got {self.seed}"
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
    norms = np.linalg.norm(poses[:, 3:], axis=1, keepdims=True)
    if len(poses) and norms.min() < 0.5:
        msg = "surface features hold orientations that are not unit quaternions"
        raise FeaturesError(msg)
    poses = np.concatenate([poses[:, :3], poses[:, 3:] / norms], axis=1)
    positions = poses[:, :3].copy()
    return SurfaceFeatures(poses, curvatures, estimate_object_pose(positions), positions, stamp)


@dataclass(frozen=True)
class ObjectSeen:
    """The latest object: its features, the clock time (s) they arrived, a running number
    (1 for the first object), and ``tag``: whatever the caller attached (the node keeps the
    source message's header there)."""

    features: SurfaceFeatures
    received: float
    number: int
    tag: object = None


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

    # ------------------------------------------------------------------ state

    @property
    def has_model(self) -> bool:
        return self._predictor is not None

    @property
    def no_model_reason(self) -> str:
        return self._no_model_reason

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
        """The object to push; :class:`RequestError` when none was seen or it is stale.

        Age is ``now`` minus the features' source stamp (the cloud's), so a camera that
        stopped is noticed even if features were re-sent.
        """
        seen = self.latest
        if seen is None:
            msg = (
                "no object seen yet on /surface_features: is pointcloud_node running and the "
                "object in the camera's view?"
            )
            raise RequestError(msg)
        age = now - seen.features.stamp
        limit = self.settings.stale_after
        if limit > 0.0 and age > limit:
            msg = (
                f"the latest object was seen {age:.1f} s ago, more than stale_after = {limit:g} s:"
                " check that the camera and pointcloud_node are running and the object is in "
                "view (or raise the predictor's stale_after parameter)"
            )
            raise RequestError(msg)
        return seen

    def query_poses(self, seen: ObjectSeen, n: int) -> dict[Link, QueryPoses]:
        """The ``n`` best query poses of each link on ``seen``, best first. A link with no
        feasible pose is left out; :class:`PredictionError` when no link has one."""
        predictor = self._require_predictor()
        out, errors = {}, []
        with self._predict_lock:
            for link in QUERY_LINKS:
                if link in predictor.model.contact_models:
                    try:
                        out[link] = predictor.query_poses(seen.features, link, n)
                    except LearningError as err:
                        errors.append(str(err))
        if not out:
            raise PredictionError("; ".join(errors) or "the model has no link contact model")
        return out

    def predict(self, request: PushRequest, now: float) -> tuple[ObjectSeen, PushPrediction]:
        """Answer ``request`` on the current object: RequestError / PredictionError."""
        predictor = self._require_predictor()
        seen = self.current_object(now)
        features = seen.features
        if request.link_pose is not None:
            self._check_link_pose(request, features)
        action = (request.linear_x, request.angular_z, request.duration)
        try:
            with self._predict_lock:
                prediction = predictor.predict(
                    features, action,
                    link=request.link, link_pose=request.link_pose,
                    num_env_contacts=request.num_env_contacts,
                    num_predictions=request.num_predictions,
                    rng=np.random.default_rng(self.settings.seed),
                )  # fmt: skip
        except LearningError as err:
            msg = f"the predictor cannot answer this request: {err}"
            raise PredictionError(msg) from err
        return seen, prediction

    def _require_predictor(self) -> PushPredictor:
        predictor = self._predictor
        if predictor is None:
            raise PredictionError(self._no_model_reason)
        return predictor

    def _check_link_pose(self, request: PushRequest, features: SurfaceFeatures) -> None:
        link, pose = request.link, request.link_pose
        assert link is not None and pose is not None  # validate_request guarantees both
        if collides_with_object(pose, link, features.positions)[0]:
            msg = (
                f"the robot cannot take this link_pose: with its {link.value} link there, the "
                "robot overlaps the object; move the link back along its x axis until its face "
                "just touches the object"
            )
            raise RequestError(msg)
        gap = float(distance_to_link_face(features.positions, pose, link).min())
        if gap > self.settings.max_link_distance:
            msg = (
                f"link_pose's contact face is {gap:.3f} m from the object, more than "
                f"max_link_distance = {self.settings.max_link_distance:g} m: the model predicts "
                "pushes that start in contact; put the link's face on the object"
            )
            raise RequestError(msg)
