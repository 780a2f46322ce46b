"""Motion models conditioned on the action: any twist and duration inside a trained range.

The paper learns one motion model per action of a small action set, so a push can only be
predicted for those actions. An :class:`ActionMotionModel` is one motion model per (link,
kind) trained on pushes whose actions ``a_j = (v_j, ω_j, T_j)`` (forward speed m/s, turn
rate rad/s, duration s) were drawn from an :class:`ActionRange`; the action becomes part
of the kernel's condition,

    M(m_v | c, a) ∝ Σ_j w_j 𝓜(m_v | m_j^{s_j}) 𝒦(c | c_j) 𝒜(a | a_j),

with the contact kernel ``𝒦`` (and contact context) of
:class:`~pioneer_push_predictor.learning.motion.MotionModel` unchanged. The action enters
through quantities that make pushes of different actions comparable:

- the commanded **travel** ``d = v T`` (m) and **turn** ``θ = ω T`` (rad) — under
  quasi-static pushing the path of the pusher decides the motion, not how fast it is
  driven;
- the **speed** ``v`` — what is left of the dynamics (the object still slides when the
  command ends);
- **motion scaling**: kernel ``j``'s motion is raised to the power
  ``s_j = (d / d_j)^α`` (:func:`~pioneer_push_predictor.geometry.pose_power`: the same
  screw, ``s_j`` times as far), so a kernel of a 0.3 m push speaks for a 0.4 m push after
  moving on along its screw; its turn then is ``s_j θ_j``.

``log 𝒜(a | a_j) = −½ [(ln(d/d_j)/σ_d)² + ((θ − s_j θ_j)/σ_θ)² + (ln(v/v_j)/σ_v)²]``
with the :class:`ActionBandwidths` (a σ of 0 drops its term; ``α`` = 0 keeps the motions
as they are). The bandwidths are chosen on a validation set over the same range
(:mod:`pioneer_push_predictor.training.actions`); docs/method.md lists what was tried.

A model answers only inside its range: :meth:`ActionMotionModel.at` refuses any other
action with a message naming the range. :func:`conditioned_motion_model` is what
:func:`find_motion_model` falls back to when no
discrete model was trained on the action exactly.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.density import logsumexp_rows
from pioneer_push_predictor.geometry import pose_power
from pioneer_push_predictor.geometry.se3 import FloatArray, as_float
from pioneer_push_predictor.learning.contact import (
    ContactSettings,
    EnvironmentContactModel,
    LinkContactModel,
)
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.learning.model import PushModel, context_model
from pioneer_push_predictor.learning.motion import (
    EXPERT_LOG_WEIGHT_RANGE,
    FAMILIAR_QUANTILE,
    Action,
    ActionLike,
    MotionBandwidths,
    MotionExpert,
    MotionKind,
    MotionModel,
    MotionSettings,
    TrainingPush,
    motion_curvature_sigma,
    train_motion_models,
)
from pioneer_push_predictor.learning.query import QuerySettings
from pioneer_push_predictor.rng import RngLike, as_generator
from pioneer_push_predictor.robot import Link, parse_link

#: The ``action`` of an action-conditioned model: it matches no action exactly.
ANY_ACTION = Action(float("nan"), float("nan"), float("nan"))
#: An action lies inside a range when it is at most this far outside (SI units).
RANGE_TOLERANCE = 1e-6
#: Kernels whose leave-one-out support sets the familiarity threshold (evenly spaced).
FAMILIARITY_QUERIES = 2000
#: Query kernels per block of that computation.
FAMILIARITY_BLOCK = 250
#: The turn rate bound of the default ranges: 20°/s.
MAX_TURN_RATE = float(np.deg2rad(20.0))


def _interval(value: Sequence[float], what: str, positive: bool) -> tuple[float, float]:
    lo, hi = (float(v) for v in value)
    if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
        msg = f"{what} range must be finite with low <= high, got {lo:g}..{hi:g}"
        raise LearningError(msg)
    if positive and lo <= 0.0:
        msg = f"{what} range must be above 0, got {lo:g}..{hi:g}"
        raise LearningError(msg)
    return lo, hi


@dataclass(frozen=True)
class ActionRange:
    """Closed intervals of forward ``speed`` (m/s, > 0), ``turn_rate`` (rad/s, + turns
    left) and ``duration`` (s, > 0) of the actions a model is trained on (and answers)."""

    speed: tuple[float, float] = (0.05, 0.30)
    turn_rate: tuple[float, float] = (-MAX_TURN_RATE, MAX_TURN_RATE)
    duration: tuple[float, float] = (1.0, 6.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "speed", _interval(self.speed, "speed", True))
        object.__setattr__(self, "turn_rate", _interval(self.turn_rate, "turn rate", False))
        object.__setattr__(self, "duration", _interval(self.duration, "duration", True))

    def contains(self, action: ActionLike) -> bool:
        """Is ``action`` ``(v, ω, T)`` inside (within :data:`RANGE_TOLERANCE`)?"""
        a = Action(*map(float, action))
        bounds = (self.speed, self.turn_rate, self.duration)
        return all(
            lo - RANGE_TOLERANCE <= x <= hi + RANGE_TOLERANCE
            for x, (lo, hi) in zip(a, bounds, strict=True)
        )

    def describe(self) -> str:
        """E.g. ``vx 0.05..0.3 m/s, wz -20..20 deg/s, 1..6 s``."""
        w = np.rad2deg(self.turn_rate)
        return (
            f"vx {self.speed[0]:g}..{self.speed[1]:g} m/s, wz {w[0]:.4g}..{w[1]:.4g} deg/s, "
            f"{self.duration[0]:g}..{self.duration[1]:g} s"
        )

    def sample(self, n: int, rng: RngLike = None) -> list[Action]:
        """``n`` actions: speed and duration log-uniform (short and slow pushes as densely
        covered, relative to their size, as long and fast ones), turn rate uniform."""
        gen = as_generator(rng)
        v_lo, v_hi = np.log(self.speed)
        v = np.exp(gen.uniform(v_lo, v_hi, size=n))
        w = gen.uniform(*self.turn_rate, size=n)
        t_lo, t_hi = np.log(self.duration)
        t = np.exp(gen.uniform(t_lo, t_hi, size=n))
        return [Action(float(a), float(b), float(c)) for a, b, c in zip(v, w, t, strict=True)]

    @classmethod
    def of_actions(cls, actions: Iterable[ActionLike]) -> ActionRange:
        """The smallest range holding every one of ``actions``."""
        a = np.array([tuple(map(float, x)) for x in actions], dtype=np.float64).reshape(-1, 3)
        if len(a) == 0:
            msg = "an action range needs at least one action"
            raise LearningError(msg)
        lo, hi = a.min(axis=0), a.max(axis=0)
        return cls((lo[0], hi[0]), (lo[1], hi[1]), (lo[2], hi[2]))


#: The trained ranges per link: the front link turns either way; the left side link only
#: keeps its face on the object while the robot turns left (a right turn swings it away,
#: as in the paper's side action set), its mirror image only while turning right.
ACTION_RANGES: dict[Link, ActionRange] = {
    Link.FRONT: ActionRange(),
    Link.SIDE: ActionRange(turn_rate=(0.0, MAX_TURN_RATE)),
    Link.SIDE_RIGHT: ActionRange(turn_rate=(-MAX_TURN_RATE, 0.0)),
}


@dataclass(frozen=True)
class ActionBandwidths:
    """The action kernel ``𝒜`` (module docstring): ``travel_sigma`` σ_d of ``ln(d/d_j)``,
    ``turn_sigma`` σ_θ (rad), ``speed_sigma`` σ_v of ``ln(v/v_j)`` (0: the term is not
    used), ``scaling`` the exponent α of the motion scaling ``s_j = (d/d_j)^α``."""

    travel_sigma: float = 0.2
    turn_sigma: float = 0.1
    speed_sigma: float = 0.5
    scaling: float = 1.0

    def __post_init__(self) -> None:
        for name in ("travel_sigma", "turn_sigma", "speed_sigma", "scaling"):
            value = float(getattr(self, name))
            if not (np.isfinite(value) and value >= 0.0):
                msg = f"action bandwidth {name} must be finite and >= 0, got {value!r}"
                raise LearningError(msg)
            object.__setattr__(self, name, value)


def _action_array(actions: ArrayLike) -> FloatArray:
    a = np.asarray(actions, dtype=np.float64).reshape(-1, 3)
    if not np.all(np.isfinite(a)) or np.any(a[:, 0] <= 0.0) or np.any(a[:, 2] <= 0.0):
        msg = "action-conditioned kernels need finite actions with speed > 0 and duration > 0"
        raise LearningError(msg)
    return a


@dataclass(frozen=True)
class ActionMotionModel(MotionModel):
    """A :class:`~pioneer_push_predictor.learning.motion.MotionModel` of one (link, kind)
    over a range of actions: ``actions`` ``(K, 3)`` each kernel's ``(v, ω, T)``,
    ``action_range`` the actions it answers, ``action_bandwidths`` its action kernel.
    ``action`` is :data:`ANY_ACTION`; :meth:`at` gives the model at one action."""

    actions: FloatArray | None = None
    action_range: ActionRange = field(default_factory=ActionRange)
    action_bandwidths: ActionBandwidths = field(default_factory=ActionBandwidths)
    #: Familiarity references computed at training time, as ``(contact kernel key, value)``
    #: pairs (:meth:`support_key`): a model over a range holds tens of thousands of
    #: kernels, and the reference costs seconds; a pair whose key does not match the kernel
    #: in force (other bandwidths) is not used.
    known_support: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.actions is None:
            msg = "an action-conditioned motion model needs each kernel's action (K, 3)"
            raise LearningError(msg)
        a = _action_array(self.actions)
        if len(a) != len(self.u):
            msg = f"actions must be (K, 3) with K = {len(self.u)}, got {a.shape}"
            raise LearningError(msg)
        object.__setattr__(self, "actions", a)

    def covers(self, action: ActionLike) -> bool:
        return self.action_range.contains(action)

    def answers_like(self, other: MotionModel) -> bool:
        # Any action of the range: the type, the link and the kind decide.
        return type(other) is type(self) and (other.link, other.kind) == (self.link, self.kind)

    def _kernels_of(self, rows: slice) -> dict[str, Any]:
        assert self.actions is not None  # checked in __post_init__
        return {**super()._kernels_of(rows), "actions": self.actions[rows], "known_support": ()}

    def _stacked_with(self, extra: MotionModel) -> dict[str, Any]:
        assert isinstance(extra, ActionMotionModel) and extra.actions is not None
        assert self.actions is not None
        actions = np.vstack([self.actions, extra.actions])
        return {**super()._stacked_with(extra), "actions": actions, "known_support": ()}

    def support_key(self) -> str:
        """What the familiarity reference depends on besides the kernels: the contact
        kernel's bandwidths, ``σ_r`` and the context bandwidths."""
        b = self.bandwidths
        sigma = self.context_sigma
        return json.dumps(
            {
                "contact_sigma_p": b.contact_sigma_p,
                "contact_kappa": b.contact_kappa,
                "sigma_r": [float(x) for x in np.ravel(self.sigma_r)],
                "context_sigma": None if sigma is None else [float(x) for x in sigma],
            },
            sort_keys=True,
        )

    def with_known_support(self) -> ActionMotionModel:
        """This model with its familiarity reference under the kernel in force stored in
        :attr:`known_support` (computed now unless it is there already)."""
        key = self.support_key()
        if key in dict(self.known_support):
            return self
        return replace(self, known_support=(*self.known_support, (key, self._familiar_support)))

    @cached_property
    def _familiar_support(self) -> float:
        """As the discrete models' (leave-one-out support, 10th percentile), over at most
        :data:`FAMILIARITY_QUERIES` evenly spaced kernels and in blocks: a model over a range
        holds tens of thousands of object–environment kernels, too many for the full
        ``K × K`` matrix. Taken from :attr:`known_support` when it holds the kernel in
        force."""
        known = dict(self.known_support).get(self.support_key())
        if known is not None:
            return float(known)
        k = len(self.u)
        idx = np.unique(np.linspace(0, k - 1, min(k, FAMILIARITY_QUERIES)).round().astype(int))
        sigma = self.context_sigma
        used = None if sigma is None else np.isfinite(sigma)
        support = []
        for rows in np.array_split(idx, -(-len(idx) // FAMILIARITY_BLOCK)):
            queries = [self.u[rows, :3], self.u[rows, 3:], self.r[rows]]
            if used is not None:
                assert self.context is not None  # context_sigma is None without contexts
                queries.append(self.context[rows][:, used])
            logk = self._contact_kde.log_kernel_matrix(*queries)
            logk[np.arange(len(rows)), rows] = -np.inf
            support.append(logsumexp_rows(logk))
        return float(np.quantile(np.concatenate(support), FAMILIAR_QUANTILE))

    def at(self, action: ActionLike) -> MotionModelAt:
        """The model at ``action``; :class:`LearningError` naming the range outside it."""
        action = Action(*map(float, action))
        if not self.covers(action):
            msg = (
                f"action {action.describe()} is outside the range the {self.kind} motion model "
                f"of the {self.link.value} link was trained on ({self.action_range.describe()})"
            )
            raise LearningError(msg)
        return MotionModelAt(self, action)

    def action_terms(self, action: ActionLike) -> tuple[FloatArray, FloatArray]:
        """``(K,)`` log ``𝒜(a | a_j)`` and ``(K,)`` motion powers ``s_j`` for ``action``."""
        v, w, t = (float(x) for x in action)
        if not (v > 0.0 and t > 0.0):
            msg = f"an action needs speed > 0 and duration > 0, got {Action(v, w, t).describe()}"
            raise LearningError(msg)
        a = self.actions
        assert a is not None  # checked in __post_init__
        b = self.action_bandwidths
        log_ratio = np.log(v * t) - np.log(a[:, 0] * a[:, 2])
        scale = np.exp(b.scaling * log_ratio)
        log_k = np.zeros(len(a))
        if b.travel_sigma > 0.0:
            log_k -= 0.5 * (log_ratio / b.travel_sigma) ** 2
        if b.turn_sigma > 0.0:
            log_k -= 0.5 * ((w * t - scale * a[:, 1] * a[:, 2]) / b.turn_sigma) ** 2
        if b.speed_sigma > 0.0:
            log_k -= 0.5 * (np.log(v / a[:, 0]) / b.speed_sigma) ** 2
        return log_k, scale


@dataclass(frozen=True)
class MotionModelAt:
    """An :class:`ActionMotionModel` at one ``action``: what
    :func:`find_motion_model` returns for an action
    not trained exactly. It answers as a discrete model does (``context_sigma``,
    :meth:`conditional_log_weights`, :meth:`expert`)."""

    model: ActionMotionModel
    action: Action

    @property
    def link(self) -> Link:
        return self.model.link

    @property
    def kind(self) -> MotionKind:
        return self.model.kind

    @property
    def bandwidths(self) -> MotionBandwidths:
        return self.model.bandwidths

    @property
    def context_sigma(self) -> FloatArray | None:
        return self.model.context_sigma

    def __len__(self) -> int:
        return len(self.model)

    @cached_property
    def _terms(self) -> tuple[FloatArray, FloatArray]:
        return self.model.action_terms(self.action)

    def conditional_log_weights(
        self, u: ArrayLike, r: ArrayLike, context: ArrayLike | None = None
    ) -> FloatArray:
        """``(K,)`` normalised log ``w̃_j ∝ w_j 𝒦(c | c_j) 𝒜(a | a_j)``."""
        return self._log_weights(u, r, context)[0]

    def _log_weights(
        self, u: ArrayLike, r: ArrayLike, context: ArrayLike | None
    ) -> tuple[FloatArray, float]:
        """:meth:`conditional_log_weights` and the contact's familiarity deficit among all
        the model's kernels, whatever their action."""
        contact, deficit = self.model.contact_log_weights(u, r, context)
        logw = contact + self._terms[0]
        return logw - logsumexp_rows(logw), deficit

    def expert(
        self,
        u: ArrayLike,
        r: ArrayLike,
        h: ArrayLike,
        max_kernels: int = 256,
        context: ArrayLike | None = None,
    ) -> MotionExpert:
        """The expert of contact ``(u, r)`` at this action, its kernels' motions scaled
        (see :meth:`~pioneer_push_predictor.learning.motion.MotionModel.expert`; an
        object–environment expert's familiarity weight is that of its contact among all
        the model's kernels, whatever their action)."""
        logw, deficit = self._log_weights(u, r, context)
        order = np.argsort(-logw, kind="stable")[:max_kernels]
        order = order[logw[order] >= logw[order[0]] - EXPERT_LOG_WEIGHT_RANGE]
        m = self.model.m[order]
        if self.model.action_bandwidths.scaling != 0.0:
            m = pose_power(m, self._terms[1][order])
        m = self.model.trend_corrected(order, logw[order], m, u, context)
        b = self.model.bandwidths
        weight = 1.0 if self.kind is MotionKind.ROBOT else self.model.weight_of_deficit(deficit)
        return MotionExpert(
            as_float(h, 7, "h").reshape(7),
            np.ascontiguousarray(m[:, :3]),
            np.ascontiguousarray(m[:, 3:]),
            logw[order] - logsumexp_rows(logw[order]),
            b.motion_sigma_p,
            b.motion_kappa,
            weight,
            deficit,
        )


def conditioned_motion_model(
    models: Sequence[MotionModel], link: Link, action: Action, kind: MotionKind | str
) -> MotionModelAt:
    """The action-conditioned model of (link, kind) at ``action``; :class:`LearningError`
    naming the trained actions and ranges when none answers it."""
    link = parse_link(link)
    action = Action(*map(float, action))
    conditioned = [
        m for m in models if isinstance(m, ActionMotionModel) and m.link == link and m.kind == kind
    ]
    for model in conditioned:
        if model.covers(action):
            return model.at(action)
    known = sorted(
        {
            m.action.describe()
            for m in models
            if m.link == link and m.kind == kind and not isinstance(m, ActionMotionModel)
        }
    )
    msg = f"no {kind} motion model for the {link.value} link and action {action.describe()}"
    if conditioned:
        ranges = " or ".join(m.action_range.describe() for m in conditioned)
        msg += f": it is outside the trained range ({ranges})"
    if known or not conditioned:
        msg += f"; known: {'; '.join(known) or 'none'}"
    raise LearningError(msg)


def discrete_models(models: Iterable[MotionModel]) -> tuple[MotionModel, ...]:
    """``models`` without the action-conditioned ones."""
    return tuple(m for m in models if not isinstance(m, ActionMotionModel))


def paper_models(models: Iterable[MotionModel]) -> tuple[MotionModel, ...]:
    """What the paper's predictors use of ``models``: the discrete ones, with the kernels
    of the primary training object alone (:meth:`MotionModel.primary`)."""
    kept = (m.primary() for m in discrete_models(models))
    return tuple(m for m in kept if m is not None)


def discrete_model(model: PushModel) -> PushModel:
    """``model`` (and its curved set) as the paper's predictors use it
    (:func:`paper_models`): the trained actions alone, learned from the one training
    object."""
    curved = None if model.curved is None else discrete_model(model.curved)
    return replace(model, motion_models=paper_models(model.motion_models), curved=curved)


def merge_action_models(
    models: Sequence[MotionModel],
    ranges: dict[Link, ActionRange],
    bandwidths: ActionBandwidths | None = None,
    contact_models: dict[Link, LinkContactModel] | None = None,
    environment_model: EnvironmentContactModel | None = None,
) -> list[ActionMotionModel]:
    """One :class:`ActionMotionModel` per (link, kind) from discrete models of many
    actions: their kernels together, each with its model's action; ``ranges[link]`` the
    range it answers. ``σ_r`` as the discrete models' (that of the contact model the
    contacts come from; Scott's rule over the merged kernels without one)."""
    bandwidths = bandwidths or ActionBandwidths()
    groups: dict[tuple[Link, MotionKind], list[MotionModel]] = {}
    for m in models:
        if isinstance(m, ActionMotionModel):
            msg = "merge_action_models takes discrete models"
            raise LearningError(msg)
        groups.setdefault((m.link, m.kind), []).append(m)
    out = []
    for (link, kind), group in groups.items():
        if link not in ranges:
            msg = f"no action range given for the {link.value} link"
            raise LearningError(msg)
        u = np.concatenate([m.u for m in group])
        r = np.concatenate([m.r for m in group])
        mm = np.concatenate([m.m for m in group])
        actions = np.concatenate([np.tile(np.array(m.action, float), (len(m), 1)) for m in group])
        context = None
        if all(m.context is not None for m in group):
            context = np.concatenate([m.context for m in group])
        b = group[0].bandwidths
        source = (
            (contact_models or {}).get(link) if kind is MotionKind.ROBOT else environment_model
        )
        sigma_r = motion_curvature_sigma(r, b.curvature_factor, source)
        w = np.full(len(u), 1.0 / len(u))
        model = ActionMotionModel(
            link, ANY_ACTION, kind, u, r, mm, w, sigma_r, b, context,
            actions=actions, action_range=ranges[link], action_bandwidths=bandwidths,
        )  # fmt: skip
        out.append(model)
    return out


def train_action_motion_models(
    pushes: Sequence[TrainingPush],
    contact_models: dict[Link, LinkContactModel],
    environment_model: EnvironmentContactModel | None = None,
    settings: MotionSettings | None = None,
    contact_settings: ContactSettings | None = None,
    query_settings: QuerySettings | None = None,
    rng: RngLike = None,
    ranges: dict[Link, ActionRange] | None = None,
    bandwidths: ActionBandwidths | None = None,
) -> list[ActionMotionModel]:
    """Action-conditioned motion models of every (link, kind) in ``pushes`` (kernels as
    :func:`~pioneer_push_predictor.learning.motion.train_motion_models` makes them).

    ``ranges``: the range each link answers (default: the smallest holding its pushes'
    actions). Raises :class:`LearningError` for a push that does not drive forwards or a
    push outside its link's given range.
    """
    pushes = list(pushes)
    if not pushes:
        msg = "no pushes to learn action-conditioned motion models from"
        raise LearningError(msg)
    by_link: dict[Link, list[Action]] = {}
    for p in pushes:
        by_link.setdefault(p.link, []).append(p.action)
    _action_array([a for acts in by_link.values() for a in acts])
    given = dict(ranges or {})
    chosen = {}
    for link, actions in by_link.items():
        if link in given:
            outside = [a for a in actions if not given[link].contains(a)]
            if outside:
                msg = (
                    f"{len(outside)} {link.value}-link push(es) lie outside the range "
                    f"{given[link].describe()} (e.g. {outside[0].describe()})"
                )
                raise LearningError(msg)
            chosen[link] = given[link]
        else:
            chosen[link] = ActionRange.of_actions(actions)
    models = train_motion_models(
        pushes, contact_models, environment_model, settings, contact_settings, query_settings,
        rng,
    )  # fmt: skip
    return merge_action_models(models, chosen, bandwidths, contact_models, environment_model)


def with_action_bandwidths(
    models: Iterable[MotionModel], bandwidths: ActionBandwidths
) -> tuple[MotionModel, ...]:
    """``models`` with every action-conditioned model's action kernel replaced."""
    return tuple(
        replace(m, action_bandwidths=bandwidths) if isinstance(m, ActionMotionModel) else m
        for m in models
    )


def with_known_supports(model: PushModel) -> PushModel:
    """``model`` with every action-conditioned motion model's familiarity reference stored
    (:attr:`ActionMotionModel.known_support`) for its own bandwidths and for the model's
    context bandwidths (what the improved predictors search with): a model loaded from its
    file then predicts its first untrained action without computing them (seconds for
    tens of thousands of kernels), with the same values."""
    ctx = context_model(model)
    out = []
    for m, mc in zip(model.motion_models, ctx.motion_models, strict=True):
        if isinstance(m, ActionMotionModel) and isinstance(mc, ActionMotionModel):
            pairs = dict(m.with_known_support().known_support)
            pairs.update(mc.with_known_support().known_support)
            m = replace(m, known_support=tuple(pairs.items()))
        out.append(m)
    return replace(model, motion_models=tuple(out))


def action_models(models: Iterable[MotionModel]) -> tuple[ActionMotionModel, ...]:
    """The action-conditioned models among ``models``."""
    return tuple(m for m in models if isinstance(m, ActionMotionModel))


def trained_exactly(
    models: Sequence[MotionModel], link: Link, action: Action, kind: MotionKind | str
) -> bool:
    """Whether a discrete model of (link, kind) was trained on ``action`` exactly (what
    :func:`find_motion_model` answers with before it falls back to an action-conditioned
    model)."""
    return any(
        m.link == link and m.kind == kind and m.action.matches(action)
        for m in models
        if not isinstance(m, ActionMotionModel)
    )


def find_motion_model(
    models: Sequence[MotionModel], link: Link, action: Action, kind: MotionKind | str
) -> MotionModel | MotionModelAt:
    """The model of (link, action, kind): the discrete model trained on ``action`` exactly,
    else an action-conditioned model whose range holds it, at that action
    (:func:`conditioned_motion_model`, a :class:`MotionModelAt`);
    :class:`LearningError` naming the known actions and ranges otherwise."""
    for model in models:
        if model.link == link and model.kind == kind and model.action.matches(action):
            return model
    return conditioned_motion_model(models, link, action, kind)
