"""Motion models (paper §IV-C): how a contact frame moves under an action, given the contact.

For one (link, action) a :class:`MotionModel` holds kernels ``(u_j, r_j, m_j)`` from
training pushes: the contact ``c_j = (u_j, r_j)`` (body relative to the contact frame ``v``,
curvature) and the **local motion** of the contact frame, ``v' = v ∘ m_j``. The conditional

    M(m_v | c, a) = Σ_j w_j 𝓜(m_v | m_j) 𝒦(c | c_j) / Σ_j w_j 𝒦(c | c_j)

is, for a fixed contact, a mixture over motions with weights ``w̃_j ∝ w_j 𝒦(c | c_j)``
(computed in log space, so a contact unlike all training contacts still gets a proper
mixture of its nearest kernels). :meth:`MotionModel.expert` freezes that mixture and the
contact's ``h = v⁻¹ ∘ b``: a :class:`MotionExpert` is a density over the object's local
motion ``m_b`` through the conjugation ``m_v = h ∘ m_b ∘ h⁻¹`` (paper §III-B; measure
preserving, so no Jacobian).

Friction is sampled per rollout and marginalised (it is not a conditioning variable).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from functools import cached_property
from typing import Any, NamedTuple, TypeAlias

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.density import (
    GaussianBlock,
    ProductKDE,
    QuaternionBlock,
    logsumexp_rows,
    sample_antipodal_vmf,
)
from pioneer_push_predictor.density.kde import Block
from pioneer_push_predictor.density.kernels import (
    LOG_2,
    gaussian_log_normalizer,
    log_antipodal_vmf_from_dot,
    log_vmf_normalizer,
)
from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.geometry import compose, inverse, relative, transform_points
from pioneer_push_predictor.geometry.se3 import (
    FloatArray,
    as_float,
    quat_from_rotvec,
    quat_to_rotvec,
)
from pioneer_push_predictor.learning.contact import (
    MIN_CURVATURE_SIGMA,
    ContactModel,
    ContactSettings,
    EnvironmentContactModel,
    LinkContactModel,
)
from pioneer_push_predictor.learning.context import (
    environment_context,
    object_centre,
    robot_context,
)
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.learning.query import (
    CONTACT_CHOICES,
    QuerySettings,
    contact_frame_by,
    environment_log_q,
    sample_environment_frames,
)
from pioneer_push_predictor.rng import RngLike, as_generator
from pioneer_push_predictor.robot import Link, link_pose_from_base, parse_link

#: Two actions are the same when velocities and duration agree to this (SI units).
ACTION_TOLERANCE = 1e-6
#: Training contacts less supported than this quantile of them count as unfamiliar.
FAMILIAR_QUANTILE = 0.1
#: Conditional weights below ``max − this`` (log) are dropped from an expert.
EXPERT_LOG_WEIGHT_RANGE = 25.0


class Action(NamedTuple):
    """A push: base velocity ``linear_x`` (m/s), ``angular_z`` (rad/s) held ``duration`` s."""

    linear_x: float
    angular_z: float
    duration: float

    def matches(self, other: Action) -> bool:
        return all(abs(a - b) <= ACTION_TOLERANCE for a, b in zip(self, other, strict=True))

    def describe(self) -> str:
        return (
            f"vx={self.linear_x:g} m/s, wz={np.rad2deg(self.angular_z):g} deg/s, "
            f"{self.duration:g} s"
        )


#: An :class:`Action` or any ``(v, ω, T)`` sequence or ``(3,)`` array.
ActionLike: TypeAlias = Action | Sequence[float] | FloatArray

#: The paper's actions (§V-A): 0.1 m/s for 4 s, straight and ±10°/s.
STRAIGHT = Action(0.1, 0.0, 4.0)
TURN_LEFT = Action(0.1, float(np.deg2rad(10.0)), 4.0)
TURN_RIGHT = Action(0.1, float(-np.deg2rad(10.0)), 4.0)


@dataclass(frozen=True)
class TrainingPush:
    """One training push, all poses ``(7,)`` in the world (odom) frame.

    Give either ``features`` (the object's features at the start: the contact frames are
    then chosen as at prediction time) or ``contact_frame`` ``(7,)`` (a contact frame ``v``
    in the convention of :mod:`~pioneer_push_predictor.learning.frames`) with its
    ``curvature`` ``(2,)``. ``link_pose`` is the link's pose at the start of the push.
    """

    link: Link
    link_pose: FloatArray
    action: Action
    friction: float
    object_start: FloatArray
    object_end: FloatArray
    features: SurfaceFeatures | None = None
    contact_frame: FloatArray | None = None
    curvature: FloatArray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "link", parse_link(self.link))
        object.__setattr__(self, "action", Action(*map(float, self.action)))
        for name in ("link_pose", "object_start", "object_end"):
            object.__setattr__(self, name, as_float(getattr(self, name), 7, name).reshape(7))
        if self.features is None and self.contact_frame is None:
            msg = "a training push needs the object's features or a contact frame"
            raise LearningError(msg)
        if self.contact_frame is not None and self.curvature is None:
            msg = "a training push with a contact frame needs its curvature (2,)"
            raise LearningError(msg)

    @classmethod
    def from_dataset(
        cls,
        robot_start: ArrayLike,
        link: Link | str,
        twist: ArrayLike,
        duration: float,
        friction: float,
        object_start: ArrayLike,
        object_end: ArrayLike,
        object_features: SurfaceFeatures,
    ) -> TrainingPush:
        """From one row of a rollout dataset: robot base pose, link, ``(vx, wz)``, …

        ``object_features``: the training object's single shot expressed in the **object
        frame**; it is moved to ``object_start`` here.
        """
        link = parse_link(link)
        vx, wz = np.asarray(twist, dtype=np.float64).reshape(2)
        return cls(
            link,
            link_pose_from_base(robot_start, link),
            Action(float(vx), float(wz), float(duration)),
            float(friction),
            np.asarray(object_start, dtype=np.float64),
            np.asarray(object_end, dtype=np.float64),
            features=features_to_world(object_features, object_start),
        )


def features_to_world(features: SurfaceFeatures, object_pose: ArrayLike) -> SurfaceFeatures:
    """Features given in an object frame, moved to ``object_pose`` (world)."""
    object_pose = as_float(object_pose, 7, "object pose")
    return SurfaceFeatures(
        compose(object_pose, features.poses),
        features.curvatures,
        compose(object_pose, features.object_pose),
        transform_points(object_pose, features.points.reshape(-1, 3)),
        features.stamp,
    )


@dataclass(frozen=True)
class MotionBandwidths:
    """Bandwidths of motion models: contact kernel ``𝒦`` (``contact_sigma_p`` m,
    ``contact_kappa``, ``σ_r`` = ``curvature_factor`` × the curvature bandwidths of the
    contact model the kernels' contacts come from, see :func:`train_motion_models`) and
    motion kernel ``𝓜`` (``motion_sigma_p`` m, ``motion_kappa``).

    Context (:mod:`~pioneer_push_predictor.learning.context`; 0 = not used, the paper's
    models): ``object_sigma`` (m) of the object centre's position in the contact frame,
    ``push_sigma`` (m) of the link's position in an object–environment frame.

    ``familiarity_scale`` (nats; 0 = off): object–environment experts whose contact is
    less familiar than most training contacts speak with less weight
    (:meth:`MotionModel.familiarity_weight`).

    ``trend_ridge`` (0 = off; the context models only): an expert's kernel motions are
    moved to its contact along their local linear trend in the contact's position and
    context (:func:`transported_motions`, with this ridge), instead of being averaged
    over the contacts the bandwidths span.
    """

    contact_sigma_p: float = 0.01
    contact_kappa: float = 100.0
    curvature_factor: float = 1.0
    motion_sigma_p: float = 0.01
    motion_kappa: float = 1000.0
    object_sigma: float = 0.0
    push_sigma: float = 0.0
    familiarity_scale: float = 0.0
    trend_ridge: float = 0.0

    @property
    def uses_context(self) -> bool:
        return self.object_sigma > 0.0 or self.push_sigma > 0.0


#: The ridge of the improved models' local linear trend (``MotionBandwidths.trend_ridge``),
#: chosen on validation shapes (``scripts/extra_object_check.py``: RO+3OE's best-prediction
#: mean d_norm over the nominal, perturbed and untrained-action pushes 0.0559 without the
#: trend, 0.0531 at 0.3, 0.0531 at 1).
TREND_RIDGE = 0.3

#: The improved predictors' starting bandwidths (tuned on the validation set by
#: ``pioneer-push train --validation``; the trend's ridge is not tuned there).
CONTEXT_BANDWIDTHS = MotionBandwidths(object_sigma=0.01, push_sigma=0.02, trend_ridge=TREND_RIDGE)


@dataclass(frozen=True)
class MotionSettings:
    """Training settings: ``oe_frames_per_push`` object–environment frames per push;
    ``bandwidths``: the paper-faithful predictors' (no context); ``context_bandwidths``:
    the improved predictors' (with the contexts of
    :mod:`~pioneer_push_predictor.learning.context`); ``contact_choice``: how a training
    push's robot–object contact frame is chosen — ``density`` (the paper's: the feature
    the contact model scores highest) or ``support`` (where the link face meets the
    surface, :func:`~pioneer_push_predictor.learning.query.support_contact_frame`)."""

    oe_frames_per_push: int = 5
    bandwidths: MotionBandwidths = field(default_factory=MotionBandwidths)
    context_bandwidths: MotionBandwidths = CONTEXT_BANDWIDTHS
    contact_choice: str = "density"

    def __post_init__(self) -> None:
        if self.contact_choice not in CONTACT_CHOICES:
            msg = f"contact_choice must be one of {CONTACT_CHOICES}, got {self.contact_choice!r}"
            raise LearningError(msg)


class MotionKind(StrEnum):
    """Which contact a motion model's kernels are about (a ``str``: equal to its value,
    which model files store)."""

    ROBOT = "robot"  # robot–object: the link's contact frame
    ENVIRONMENT = "environment"  # object–environment: frames sampled on the object


@dataclass(frozen=True)
class MotionModel:
    """Kernels of one (link, action, kind) motion model (:class:`MotionKind`; a plain
    ``"robot"``/``"environment"`` is converted). ``u``/``m`` ``(K, 7)``, ``r`` ``(K, 2)``,
    ``weights`` ``(K,)``, ``sigma_r`` ``(2,)``; ``context`` ``(K, C)`` each kernel's context
    (:mod:`~pioneer_push_predictor.learning.context`; None for models trained without);
    ``primary_kernels``: how many of the kernels, the first ones, come from the model's
    primary training object (the paper's one), the others from an extra training object
    (:func:`with_extra_kernels`) that only the improved predictors use; None: all do."""

    link: Link
    action: Action
    kind: MotionKind
    u: FloatArray
    r: FloatArray
    m: FloatArray
    weights: FloatArray
    sigma_r: FloatArray
    bandwidths: MotionBandwidths
    context: FloatArray | None = None
    primary_kernels: int | None = None

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "kind", MotionKind(self.kind))
        except ValueError:
            msg = f"motion model kind must be one of {', '.join(MotionKind)}, got {self.kind!r}"
            raise LearningError(msg) from None
        k = len(self.u)
        if k == 0 or self.u.shape != (k, 7) or self.m.shape != (k, 7) or self.r.shape != (k, 2):
            msg = f"motion model needs K > 0 kernels with u, m (K, 7), r (K, 2); got {k}"
            raise LearningError(msg)
        if self.context is not None and (self.context.ndim != 2 or len(self.context) != k):
            msg = f"motion model context must be (K, C) with K = {k}, got {self.context.shape}"
            raise LearningError(msg)
        if self.primary_kernels is not None and not 0 <= self.primary_kernels <= k:
            msg = f"primary_kernels must be in 0…{k} (the kernels), got {self.primary_kernels}"
            raise LearningError(msg)

    @property
    def context_sigma(self) -> FloatArray | None:
        """``(C,)`` bandwidths of the context block, None when it is not used."""
        b = self.bandwidths
        if self.context is None or not b.uses_context:
            return None
        n = self.context.shape[1]
        sigma = np.full(n, b.object_sigma)
        sigma[2:] = b.push_sigma
        sigma[sigma <= 0.0] = np.inf
        return sigma

    def __len__(self) -> int:
        return len(self.u)

    def primary(self) -> MotionModel | None:
        """This model with the kernels of its primary training object alone (itself when
        it has no others), None when it has none of them: what the paper's predictors
        use."""
        if self.primary_kernels is None:
            return self
        n = self.primary_kernels
        if n == 0:
            return None
        return replace(self, **self._kernels_of(slice(0, n)), primary_kernels=None)

    def _kernels_of(self, rows: slice) -> dict[str, Any]:
        """The per-kernel fields of ``rows`` (for :func:`dataclasses.replace`), weights
        renormalised."""
        w = self.weights[rows]
        context = None if self.context is None else self.context[rows]
        return {"u": self.u[rows], "r": self.r[rows], "m": self.m[rows],
                "weights": w / w.sum(), "context": context}  # fmt: skip

    def _stacked_with(self, extra: MotionModel) -> dict[str, Any]:
        """The per-kernel fields of this model's kernels followed by ``extra``'s, every
        kernel weighted alike (for :func:`dataclasses.replace`)."""
        n, k = len(self), len(extra)
        weights = np.concatenate([self.weights * n, extra.weights * k])
        context = None
        if self.context is not None and extra.context is not None:
            context = np.vstack([self.context, extra.context])
        return {"u": np.vstack([self.u, extra.u]), "r": np.vstack([self.r, extra.r]),
                "m": np.vstack([self.m, extra.m]), "weights": weights / weights.sum(),
                "context": context}  # fmt: skip

    def answers_like(self, other: MotionModel) -> bool:
        """Do ``other``'s kernels belong to this model: the same type, link, kind and
        action?"""
        return (
            type(other) is type(self)
            and (other.link, other.kind) == (self.link, self.kind)
            and self.action.matches(other.action)
        )

    @cached_property
    def _contact_kde(self) -> ProductKDE:
        b = self.bandwidths
        blocks: list[Block] = [
            GaussianBlock(self.u[:, :3], b.contact_sigma_p),
            QuaternionBlock(self.u[:, 3:], b.contact_kappa),
            GaussianBlock(self.r, self.sigma_r),
        ]
        sigma = self.context_sigma
        if sigma is not None:
            assert self.context is not None  # context_sigma is None without contexts
            used = np.isfinite(sigma)
            blocks.append(GaussianBlock(self.context[:, used], sigma[used]))
        return ProductKDE.from_weights(tuple(blocks), self.weights)

    def _log_kernels(
        self, u: ArrayLike, r: ArrayLike, context: ArrayLike | None = None
    ) -> FloatArray:
        """``(K,)`` unnormalised log ``w_j 𝒦(c | c_j)``."""
        u = as_float(u, 7, "contact pose").reshape(1, 7)
        r = np.asarray(r, dtype=np.float64).reshape(1, 2)
        queries = [u[:, :3], u[:, 3:], r]
        sigma = self.context_sigma
        if sigma is not None:
            if context is None:
                msg = "this motion model conditions on a context; give the contact's context"
                raise LearningError(msg)
            c = np.asarray(context, dtype=np.float64).reshape(1, -1)
            queries.append(c[:, np.isfinite(sigma)])
        out: FloatArray = self._contact_kde.log_kernel_matrix(*queries)[0]
        return out

    def conditional_log_weights(
        self, u: ArrayLike, r: ArrayLike, context: ArrayLike | None = None
    ) -> FloatArray:
        """``(K,)`` normalised log ``w̃_j ∝ w_j 𝒦(c | c_j)`` for one contact ``(7,)``, ``(2,)``
        (and its context ``(C,)`` when the bandwidths use one)."""
        return self.contact_log_weights(u, r, context)[0]

    def contact_log_weights(
        self, u: ArrayLike, r: ArrayLike, context: ArrayLike | None = None
    ) -> tuple[FloatArray, float]:
        """:meth:`conditional_log_weights` and :meth:`familiarity_deficit` of one contact,
        from one evaluation of the contact kernels."""
        logk = self._log_kernels(u, r, context)
        support = logsumexp_rows(logk)
        deficit = 0.0 if len(self.u) < 2 else max(0.0, self._familiar_support - float(support))
        return logk - support, deficit

    def prepare(self) -> None:
        """Compute now what the first prediction would otherwise compute: the familiarity
        reference of :meth:`familiarity_deficit` (kept with the model; for a model over a
        range of actions ≈ 0.6 s on one core)."""
        _ = self._familiar_support

    @cached_property
    def _familiar_support(self) -> float:
        """The 10th percentile, over the training kernels, of the log contact density at
        each kernel's own contact from all the others (leave-one-out): how well a
        typical training contact is supported."""
        queries = [self.u[:, :3], self.u[:, 3:], self.r]
        sigma = self.context_sigma
        if sigma is not None:
            assert self.context is not None  # context_sigma is None without contexts
            queries.append(self.context[:, np.isfinite(sigma)])
        logk = self._contact_kde.log_kernel_matrix(*queries)
        np.fill_diagonal(logk, -np.inf)
        return float(np.quantile(logsumexp_rows(logk), FAMILIAR_QUANTILE))

    def familiarity_deficit(
        self, u: ArrayLike, r: ArrayLike, context: ArrayLike | None = None
    ) -> float:
        """How much less familiar this contact is than the least familiar 10 % of training
        contacts: their log contact density minus this one's (nats), 0 when it is at least
        as well supported (and for a model of fewer than two kernels)."""
        return self.contact_log_weights(u, r, context)[1]

    def familiarity_weight(
        self, u: ArrayLike, r: ArrayLike, context: ArrayLike | None = None
    ) -> float:
        """The weight of this contact's expert in the product: 1 when it is familiar, and
        ``exp(−deficit / familiarity_scale)`` below (:meth:`familiarity_deficit`; 1 with
        the scale 0)."""
        return self.weight_of_deficit(self.familiarity_deficit(u, r, context))

    def weight_of_deficit(self, deficit: float) -> float:
        """``exp(−deficit / familiarity_scale)`` (1 with the scale 0)."""
        scale = self.bandwidths.familiarity_scale
        return 1.0 if scale <= 0.0 else float(np.exp(-deficit / scale))

    def trend_corrected(
        self,
        order: np.ndarray,
        log_w: FloatArray,
        m: FloatArray,
        u: ArrayLike,
        context: ArrayLike | None,
    ) -> FloatArray:
        """The motions ``m`` of the kernels ``order`` (log weights ``log_w``) moved to
        the query contact ``u`` (and ``context``) along their local linear trend
        (:func:`transported_motions`): in the contact's position and the context, each in
        its bandwidth."""
        b = self.bandwidths
        if b.trend_ridge <= 0.0 or not b.uses_context:  # the paper's models: as published
            return m
        q = as_float(u, 7, "contact pose").reshape(7)
        parts = [(self.u[order, :3] - q[:3]) / b.contact_sigma_p]
        sigma = self.context_sigma
        if sigma is not None and context is not None and self.context is not None:
            used = np.isfinite(sigma)
            c = np.asarray(context, dtype=np.float64).reshape(-1)
            parts.append((self.context[order][:, used] - c[used]) / sigma[used])
        return transported_motions(m, log_w, np.concatenate(parts, axis=1), b.trend_ridge)

    def expert(
        self,
        u: ArrayLike,
        r: ArrayLike,
        h: ArrayLike,
        max_kernels: int = 256,
        context: ArrayLike | None = None,
    ) -> MotionExpert:
        """The expert of contact ``(u, r)`` (with its ``context``) whose frame sits at
        ``h = v⁻¹ ∘ b`` on the object.

        Keeps at most ``max_kernels`` kernels with the largest conditional weights (and
        only those within ``EXPERT_LOG_WEIGHT_RANGE`` of the largest), renormalised.
        """
        logw, deficit = self.contact_log_weights(u, r, context)
        order = np.argsort(-logw, kind="stable")[:max_kernels]
        order = order[logw[order] >= logw[order[0]] - EXPERT_LOG_WEIGHT_RANGE]
        b = self.bandwidths
        weight = 1.0 if self.kind is MotionKind.ROBOT else self.weight_of_deficit(deficit)
        m = self.trend_corrected(order, logw[order], self.m[order], u, context)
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


@dataclass(frozen=True)
class MotionExpert:
    """One expert's density over object motions ``m_b`` (object frame, ``(…, 7)`` poses).

    ``h``: ``(7,)`` contact frame → object, ``h = v⁻¹ ∘ b``; ``m_pos``/``m_quat``: ``(K, 3)``,
    ``(K, 4)`` contact-frame motion kernels; ``log_w`` ``(K,)`` normalised; ``weight``: the
    exponent of the expert's density in the product (1: a full vote; an unfamiliar
    object–environment contact gets less, :meth:`MotionModel.familiarity_weight`);
    ``deficit``: its contact's :meth:`MotionModel.familiarity_deficit` (nats); ``veto``:
    how far (nats) below :meth:`log_bound` its density is floored in a product
    (:meth:`floored_log_density`; inf: no floor, the paper's product), so that one expert
    cannot rule out a motion the others agree on by more than that.
    """

    h: FloatArray
    m_pos: FloatArray
    m_quat: FloatArray
    log_w: FloatArray
    sigma_p: float
    kappa: float
    weight: float = 1.0
    deficit: float = 0.0
    veto: float = float("inf")

    def log_bound(self) -> float:
        """A bound on :meth:`log_density`: its largest kernel weight at the kernel's
        centre (``max_k log w_k + κ`` with the normalisers)."""
        return float(
            np.max(self.log_w) + self.kappa + gaussian_log_normalizer(self.sigma_p, 3)
            + log_vmf_normalizer(self.kappa) - LOG_2
        )  # fmt: skip

    def floored_log_density(self, m_b: ArrayLike) -> FloatArray:
        """``log(M(m_b) + exp(log_bound − veto))``: the density a product multiplies."""
        out = self.log_density(m_b)
        if np.isfinite(self.veto):
            out = np.logaddexp(out, self.log_bound() - self.veto)
        return out

    def frame_motion(self, m_b: ArrayLike) -> FloatArray:
        """``m_v = h ∘ m_b ∘ h⁻¹``."""
        return compose(compose(self.h, m_b), inverse(self.h))

    def object_motion(self, m_v: ArrayLike) -> FloatArray:
        """``m_b = h⁻¹ ∘ m_v ∘ h``."""
        return compose(compose(inverse(self.h), m_v), self.h)

    def log_density(self, m_b: ArrayLike) -> FloatArray:
        """``(C,)`` log ``M(m_b | c, a)`` of object motions ``(C, 7)``; always finite."""
        m_v = self.frame_motion(as_float(m_b, 7, "object motions").reshape(-1, 7))
        p = m_v[:, :3] / self.sigma_p
        c = self.m_pos / self.sigma_p
        d2 = np.maximum((p * p).sum(1)[:, None] + (c * c).sum(1)[None] - 2.0 * p @ c.T, 0.0)
        log_rot = log_antipodal_vmf_from_dot(m_v[:, 3:] @ self.m_quat.T, self.kappa)
        log_k = self.log_w[None] - 0.5 * d2 + log_rot
        return logsumexp_rows(log_k) + gaussian_log_normalizer(self.sigma_p, 3)

    def sample(self, n: int, rng: RngLike = None) -> FloatArray:
        """``(n, 7)`` object motions ``m_b`` drawn from the expert."""
        gen = as_generator(rng)
        index = gen.choice(len(self.log_w), size=n, p=np.exp(self.log_w))
        pos = self.m_pos[index] + gen.normal(size=(n, 3)) * self.sigma_p
        quat = sample_antipodal_vmf(self.m_quat[index], self.kappa, gen)
        return self.object_motion(np.concatenate([pos, quat], axis=-1))


def transported_motions(
    m: FloatArray, log_w: FloatArray, dx: FloatArray, ridge: float
) -> FloatArray:
    """Kernel motions ``m`` ``(n, 7)`` moved to the query contact along their local
    linear trend: ``dx`` ``(n, D)`` each kernel's contact minus the query's (in
    bandwidths), ``log_w`` the kernels' normalised log weights at the query. The motions
    (position and rotation vector) are regressed on ``dx`` by weighted ridge least squares
    (``ridge`` in the units of the weighted covariance of ``dx``), and each kernel gives up
    the part its contact's offset explains: a kernel regression's first-order smoothing
    bias (Nadaraya–Watson → local linear). Unchanged when ``ridge`` ≤ 0 or fewer kernels
    than dimensions."""
    n, d = dx.shape
    if ridge <= 0.0 or n <= d + 1:
        return m
    w = np.exp(log_w - log_w.max())
    w /= w.sum()
    y = np.concatenate([m[:, :3], quat_to_rotvec(m[:, 3:])], axis=1)
    xc = dx - w @ dx
    yc = y - w @ y
    a = xc.T @ (w[:, None] * xc) + ridge * np.eye(d)
    slope = np.linalg.solve(a, xc.T @ (w[:, None] * yc))
    y = y - dx @ slope
    return np.concatenate([y[:, :3], quat_from_rotvec(y[:, 3:])], axis=1)


def with_extra_kernels(model: MotionModel | None, extra: MotionModel) -> MotionModel:
    """``model``'s primary kernels followed by ``extra``'s (a motion model of the same
    type, link, kind and action, :meth:`MotionModel.answers_like`, trained on another
    object's pushes with the same contact models), every kernel weighted alike;
    ``model``'s bandwidths and curvature bandwidth (and an action-conditioned model's range
    and action bandwidths) are kept. A ``model`` of None (no primary kernels for this
    action) gives ``extra``'s kernels alone, marked as not primary."""
    if model is None:
        return replace(extra, primary_kernels=0)
    if not model.answers_like(extra):
        msg = (
            f"extra kernels of {extra.link.value} {extra.kind} {tuple(extra.action)} do not "
            f"belong to the motion model of {model.link.value} {model.kind} "
            f"{tuple(model.action)}"
        )
        raise LearningError(msg)
    base = model.primary()
    if base is None:
        return replace(extra, primary_kernels=0, bandwidths=model.bandwidths)
    if (base.context is None) != (extra.context is None):
        msg = "extra kernels must have contexts exactly when the model's kernels have them"
        raise LearningError(msg)
    return replace(base, **base._stacked_with(extra), primary_kernels=len(base))


def frame_motion_from_object_poses(
    frames: ArrayLike, object_start: ArrayLike, object_end: ArrayLike
) -> FloatArray:
    """Local motions ``m_v = v⁻¹ ∘ (b' ∘ b⁻¹) ∘ v`` of world frames ``v`` ``(N, 7)`` rigidly
    attached to an object that moved from ``object_start`` to ``object_end``."""
    world_motion = compose(object_end, inverse(object_start))
    return relative(frames, compose(world_motion, frames))


def motion_curvature_sigma(
    r: ArrayLike, factor: float, contact_model: ContactModel | None = None
) -> FloatArray:
    """``(2,)`` curvature bandwidths ``σ_r`` of a motion model's contact kernel ``𝒦(c | c_j)``.

    The paper's ``σ_c`` is the *contact* feature bandwidth: ``factor`` × ``σ_r`` of
    ``contact_model``, the contact model that generated the kernels' contacts (the link's
    robot–object model, or the object–environment model). Scott's rule over the kernels'
    own descriptors ``r`` ``(K, 2)`` would measure how the contact frames were *selected*
    (the best-scoring feature per push, the same shot reused by every push), not how
    descriptors vary over one surface: on the MuJoCo cube it gave σ_r ≈ 1e-4, several
    times below the descriptor noise of a flat face, so an object–environment expert picked
    the face its frame was on by noise alone and vetoed the true motion. Only without a
    contact model (pushes given with their contact frames) is Scott's rule over ``r`` used.
    """
    if contact_model is not None:
        scaled: FloatArray = float(factor) * np.asarray(contact_model.sigma_r, dtype=np.float64)
        return scaled
    r = np.asarray(r, dtype=np.float64).reshape(-1, 2)
    if len(r) < 2:
        return np.full(2, MIN_CURVATURE_SIGMA)
    sigma = factor * len(r) ** (-1.0 / 6.0) * r.std(axis=0, ddof=1)
    out: FloatArray = np.maximum(sigma, MIN_CURVATURE_SIGMA)
    return out


def train_motion_models(
    pushes: Iterable[TrainingPush],
    contact_models: dict[Link, LinkContactModel],
    environment_model: EnvironmentContactModel | None = None,
    settings: MotionSettings | None = None,
    contact_settings: ContactSettings | None = None,
    query_settings: QuerySettings | None = None,
    rng: RngLike = None,
) -> list[MotionModel]:
    """Motion models for every (link, action) in ``pushes``: robot kind, and environment
    kind when ``environment_model`` is given and pushes carry features.

    Contact frames of pushes given with features are chosen as ``settings.contact_choice``
    says: by :func:`~pioneer_push_predictor.learning.query.choose_contact_frame` (as the
    paper's predictors do at prediction) or at the support point.
    The curvature bandwidth of each model's contact kernel is that of the contact model its
    contacts come from (``contact_models[link]``, ``environment_model``), scaled by
    ``curvature_factor``; Scott's rule over the kernels only for a link without one.
    """
    settings = settings or MotionSettings()
    gen = as_generator(rng)
    # Per (link, action): lists of arrays (the context lists hold None without features).
    groups: dict[tuple[Link, Action], dict[str, list[Any]]] = {}
    # Q^E depends on the features alone: computed once per shot (pushes share its features).
    log_q: dict[int, tuple[np.ndarray, FloatArray]] = {}
    for push in pushes:
        key = next(
            (k for k in groups if k[0] == push.link and k[1].matches(push.action)),
            (push.link, push.action),
        )
        g = groups.setdefault(key, {k: [] for k in ("u", "r", "m", "c", "ue", "re", "me", "ce")})
        centre = None if push.features is None else object_centre(push.features)
        if push.contact_frame is not None:
            v = as_float(push.contact_frame, 7, "contact frame").reshape(7)
            r: FloatArray = np.asarray(push.curvature, dtype=np.float64).reshape(2)
        else:
            if push.link not in contact_models:
                msg = f"no contact model for link {push.link.value!r}"
                raise LearningError(msg)
            assert push.features is not None  # a push without a contact frame has features
            cf = contact_frame_by(
                settings.contact_choice, contact_models[push.link], push.features,
                push.link_pose, query_settings, contact_settings, gen,
            )  # fmt: skip
            v, r = cf.frame, cf.r
        g["u"].append(relative(v, push.link_pose))
        g["r"].append(r)
        g["m"].append(frame_motion_from_object_poses(v, push.object_start, push.object_end))
        g["c"].append(None if centre is None else robot_context(v, centre))
        if environment_model is not None and push.features is not None:
            assert centre is not None  # the features' centre
            shot = id(push.features)
            if shot not in log_q:
                log_q[shot] = environment_log_q(environment_model, push.features,
                                                contact_settings or ContactSettings())  # fmt: skip
            ef = sample_environment_frames(
                environment_model, push.features, settings.oe_frames_per_push,
                contact_settings, gen, log_q=log_q[shot],
            )  # fmt: skip
            g["ue"].append(ef.u)
            g["re"].append(ef.r)
            g["me"].append(frame_motion_from_object_poses(ef.frames, push.object_start,
                                                          push.object_end))  # fmt: skip
            g["ce"].append(environment_context(ef.frames, centre, push.link_pose))
    b = settings.bandwidths
    models = []
    for (link, action), g in groups.items():
        for kind, (ku, kr, km, kc) in (
            (MotionKind.ROBOT, ("u", "r", "m", "c")),
            (MotionKind.ENVIRONMENT, ("ue", "re", "me", "ce")),
        ):
            if not g[ku]:
                continue
            u = np.vstack(g[ku]).reshape(-1, 7)
            r = np.vstack(g[kr]).reshape(-1, 2)
            m = np.vstack(g[km]).reshape(-1, 7)
            context = None
            if all(c is not None for c in g[kc]):
                context = np.vstack(g[kc]).reshape(len(u), -1)
            w = np.full(len(u), 1.0 / len(u))
            source = contact_models.get(link) if kind is MotionKind.ROBOT else environment_model
            sigma_r = motion_curvature_sigma(r, b.curvature_factor, source)
            models.append(MotionModel(link, action, kind, u, r, m, w, sigma_r, b, context))
    return models
