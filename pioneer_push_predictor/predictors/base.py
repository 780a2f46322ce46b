"""What every push predictor is asked, what it answers, and the registry of predictors.

A predictor answers a :class:`PushQuery` — one push on one camera shot, as the robot sees
it — with a :class:`~pioneer_push_predictor.learning.PushPrediction`: final poses of the
object frame it tracks, best first, with log-likelihoods (and, where it has one, a
covariance per prediction). Reference predictors that need what only a simulator knows
(the baseline needs the true start pose, the oracle the true shape) get it as
:class:`GroundTruth`; every other predictor must do without.

Predictors are registered by name (:func:`register`) with a :class:`PredictorSpec` that
says what they need to be built (a trained model, a curved model, ground truth) and a
factory. :func:`build_predictor` makes one from :class:`PredictorResources`; the names
are what ``pioneer-push evaluate --predictors``, the study and the service accept.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from dataclasses import dataclass, field
from enum import Enum
from typing import Generic, Protocol, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.geometry.se3 import FloatArray, as_float
from pioneer_push_predictor.learning import (
    DEFAULT_BUDGET,
    Action,
    PredictorBudget,
    PushModel,
    PushPrediction,
)
from pioneer_push_predictor.learning.motion import ActionLike
from pioneer_push_predictor.predictors.errors import PredictorError
from pioneer_push_predictor.robot import Link, base_pose_from_link, parse_link
from pioneer_push_predictor.sim.hidden import DEFAULT_FRICTION_RANGE

_T = TypeVar("_T")


@dataclass(frozen=True)
class PushQuery:
    """One push to predict. Poses ``(7,)`` ``[x, y, z, qx, qy, qz, qw]`` in the world
    (``odom``) frame, metres.

    ``features``: the object's surface features from one shot (with its segmented points);
    ``link``/``link_pose``: the bumper link that pushes and its pose at the start;
    ``robot_pose``: the base pose the robot starts from (default: from the link pose, on
    the ground); ``action``: the twist held for its duration; ``num_predictions``: how many
    to keep (None: the predictor's own default); ``camera_pose``: the depth camera's
    optical frame at the shot, when known; ``object_centre`` ``(3,)``: the object's centre
    when the caller knows it better than the shot tells (a tracker, the error budget's
    perception oracle); ``contact_index``: the feature the link touches, when known (the
    error budget's contact oracle; None: the predictor chooses).
    """

    features: SurfaceFeatures
    link: Link
    link_pose: FloatArray
    action: Action
    robot_pose: FloatArray | None = None
    num_predictions: int | None = None
    camera_pose: FloatArray | None = None
    object_centre: FloatArray | None = None
    contact_index: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "link", parse_link(self.link))
        object.__setattr__(self, "action", Action(*map(float, self.action)))
        pose = as_float(self.link_pose, 7, "link pose").reshape(7)
        object.__setattr__(self, "link_pose", pose)
        if self.robot_pose is None:
            base = base_pose_from_link(pose, self.link)
            base[2] = 0.0
            object.__setattr__(self, "robot_pose", base)
        else:
            object.__setattr__(
                self, "robot_pose", as_float(self.robot_pose, 7, "robot pose").reshape(7)
            )

    @classmethod
    def make(
        cls,
        features: SurfaceFeatures,
        link: Link | str,
        link_pose: ArrayLike,
        action: ActionLike,
        **kwargs,
    ) -> PushQuery:
        return cls(features, parse_link(link), np.asarray(link_pose), Action(*action), **kwargs)


@dataclass(frozen=True)
class GroundTruth:
    """What only the simulator knows: the object's true start pose ``(7,)`` and its object
    file (YAML text and name), the world's friction range and its kind (``nominal`` or
    ``perturbed``: how the world draws each push's hidden physics)."""

    object_start: FloatArray
    object_text: str = ""
    object_name: str = ""
    friction_range: tuple[float, float] = DEFAULT_FRICTION_RANGE
    world: str = "nominal"


class Predictor(Protocol):
    """A push predictor: ``predict(query, rng, truth)`` → prediction."""

    def predict(
        self, query: PushQuery, rng: np.random.Generator, truth: GroundTruth | None = None
    ) -> PushPrediction: ...


class Needs(Enum):
    """What a predictor needs beyond the query."""

    MODEL = "model"
    CURVED_MODEL = "curved_model"
    TRUTH = "truth"


class Family(Enum):
    """Kinds of predictors, for tables and for the service's list."""

    REFERENCE = "reference"
    LEARNED = "learned"
    PHYSICS = "physics"
    HYBRID = "hybrid"


class ShotMemo(Generic[_T]):
    """Values computed from a shot's features, kept for the last ``size`` shots (and keys).

    Keyed by the features object, which each entry keeps alive: a freed object's address
    (its id) is soon another shot's, whose value must not be this one's.
    """

    def __init__(self, size: int) -> None:
        self._size = size
        self._entries: dict[tuple[int, Hashable], tuple[SurfaceFeatures, _T]] = {}

    def get(self, features: SurfaceFeatures, compute: Callable[[], _T], key: Hashable = ()) -> _T:
        """``compute()`` for ``features`` (and ``key``), once while it is kept."""
        entry_key = (id(features), key)
        entry = self._entries.get(entry_key)
        if entry is not None and entry[0] is features:
            return entry[1]
        value = compute()
        if len(self._entries) >= self._size:
            self._entries.pop(next(iter(self._entries)))
        self._entries[entry_key] = (features, value)
        return value


@dataclass(frozen=True)
class PredictorResources:
    """What factories may use: trained models, the search budget, the world's friction,
    ``sim_threads``: the threads a physics-based predictor's rollouts may run on,
    ``sim_members``: its ensemble size (None: the predictor's own default), and
    ``sim_prior``: a world (a world file's path, or ``perturbed``) whose hidden-physics
    ranges its ensemble draws from ("": the predictor's own prior, the perturbed world's)."""

    model: PushModel | None = None
    curved_model: PushModel | None = None
    budget: PredictorBudget = DEFAULT_BUDGET
    friction_range: tuple[float, float] = DEFAULT_FRICTION_RANGE
    sim_threads: int = 1
    sim_members: int | None = None
    sim_prior: str = ""


@dataclass(frozen=True)
class PredictorSpec:
    """A registered predictor: ``name`` (command lines, files), ``label`` (tables),
    ``family``, ``needs``, ``factory``, a one-line ``description`` and ``rank`` (tables
    list predictors by rank)."""

    name: str
    label: str
    family: Family
    factory: Callable[[PredictorResources], Predictor]
    needs: frozenset[Needs] = field(default_factory=frozenset)
    description: str = ""
    rank: int = 100

    def build(self, resources: PredictorResources) -> Predictor:
        if Needs.MODEL in self.needs and resources.model is None:
            msg = f"predictor {self.name!r} needs a trained model"
            raise PredictorError(msg)
        if Needs.CURVED_MODEL in self.needs and resources.curved_model is None:
            msg = f"predictor {self.name!r} needs a model trained on a curved object"
            raise PredictorError(msg)
        return self.factory(resources)


_REGISTRY: dict[str, PredictorSpec] = {}


def register(spec: PredictorSpec) -> PredictorSpec:
    """Add ``spec`` to the registry (a name is registered once)."""
    if spec.name in _REGISTRY and _REGISTRY[spec.name] is not spec:
        msg = f"a predictor named {spec.name!r} is already registered"
        raise PredictorError(msg)
    _REGISTRY[spec.name] = spec
    return spec


def predictor_names() -> tuple[str, ...]:
    """Every registered name, in the order tables list them (by rank, then name)."""
    return tuple(sorted(_REGISTRY, key=lambda n: (_REGISTRY[n].rank, n)))


def predictor_spec(name: str) -> PredictorSpec:
    """The spec of ``name``; :class:`PredictorError` listing the names when unknown."""
    try:
        return _REGISTRY[name]
    except KeyError:
        msg = f"unknown predictor {name!r}; choose from {', '.join(predictor_names())}"
        raise PredictorError(msg) from None


def build_predictor(name: str, resources: PredictorResources) -> Predictor:
    """A ready predictor of ``name`` made from ``resources``."""
    return predictor_spec(name).build(resources)
