"""The product-of-experts push predictor (paper §IV-C, §V-B).

For a push with a given link, link pose and action, the experts are the robot–object
motion model at the contact frame ``v^L`` and, for RO+kOE, ``k`` object–environment motion
models at frames drawn from ``Q^E(v)``. The log-likelihood of an object motion ``m_b`` is the
sum of the experts' log densities (a product of experts in log space: no underflow even with
many experts). Candidates are generated and refined as the paper: each candidate is the
likeliest of ``samples_per_candidate`` samples from the experts, refined by
``iterations`` steps of simulated annealing; the ``keep`` likeliest are returned.

Search space: the robot pushes objects that slide on the ground, so by default the search
runs in SE(2) — the object's final ``(x, y, yaw)`` — lifted to SE(3) at the object's initial
height and tilt (``search="se2"``); densities are always evaluated on the SE(3) motion.
``search="se3"`` anneals in full SE(3).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Hashable
from dataclasses import dataclass, field, replace
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.density import sample_vmf_about_identity
from pioneer_push_predictor.density.kernels import (
    LOG_2,
    gaussian_log_normalizer,
    log_vmf_normalizer,
)
from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.geometry import (
    compose,
    inverse,
    quat_conjugate,
    quat_from_yaw,
    quat_multiply,
    quat_rotate,
    relative,
    yaw_from_quat,
)
from pioneer_push_predictor.geometry.se3 import FloatArray, as_float
from pioneer_push_predictor.learning.actions import (
    MotionModelAt,
    find_motion_model,
    trained_exactly,
)
from pioneer_push_predictor.learning.calibration import DensityCalibration, laplace_covariances
from pioneer_push_predictor.learning.context import (
    environment_context,
    object_centre,
    robot_context,
)
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.learning.model import PushModel
from pioneer_push_predictor.learning.motion import (
    Action,
    ActionLike,
    MotionExpert,
    MotionKind,
    MotionModel,
)
from pioneer_push_predictor.learning.query import (
    CONTACT_CHOICES,
    ContactFrame,
    QueryDensity,
    QueryPoses,
    build_query_density,
    contact_candidates,
    contact_frame_at,
    contact_frame_by,
    environment_log_q,
    sample_environment_frames,
)
from pioneer_push_predictor.rng import RngLike, as_generator
from pioneer_push_predictor.robot import Link, base_pose_from_link, parse_link

SEARCH_SPACES = ("se2", "se3")
#: Per shot and kind, results kept by :meth:`ShotCache.memo` (contact candidates per link
#: pose, experts per contact): requests on one shot reuse them.
SHOT_MEMO_LIMIT = 64
#: Expert products kept by a predictor (by their experts; the oldest dropped first):
#: repeated requests on one shot multiply the same (cached) experts.
PRODUCT_MEMO_LIMIT = 16

_T = TypeVar("_T")


@dataclass(frozen=True)
class PredictorBudget:
    """How hard the predictor searches: the one setting that trades time for accuracy.

    ``candidates`` × ``samples_per_candidate`` samples, ``iterations`` annealing steps per
    candidate, ``keep`` predictions returned. Annealing (docs/method.md): temperature linear
    from ``t_start`` to ``t_end``; proposals of ``step_translation · T`` m and rotation
    concentration ``step_kappa / T²``; worse moves accepted with probability
    ``exp(ΔL / (accept_scale · T))``. ``max_expert_kernels`` caps each expert's kernels.
    """

    candidates: int
    samples_per_candidate: int
    iterations: int
    keep: int = 10
    t_start: float = 1.0
    t_end: float = 0.1
    step_translation: float = 0.003
    step_kappa: float = 500.0
    accept_scale: float = 0.05
    max_expert_kernels: int = 256

    def __post_init__(self) -> None:
        if min(self.candidates, self.samples_per_candidate, self.keep) < 1 or self.iterations < 0:
            msg = f"budget needs candidates, samples, keep >= 1 and iterations >= 0: {self}"
            raise LearningError(msg)


#: The paper's budget (§V-B): 500 candidates, each the best of 100 samples, 100 SA steps.
PAPER_BUDGET = PredictorBudget(candidates=500, samples_per_candidate=100, iterations=100)
#: The default: a smaller search (see bench/bench_predictor.py for its cost and accuracy).
DEFAULT_BUDGET = PredictorBudget(candidates=50, samples_per_candidate=20, iterations=30)
#: Budgets by the names command lines and node parameters accept.
BUDGETS: dict[str, PredictorBudget] = {"default": DEFAULT_BUDGET, "paper": PAPER_BUDGET}


@dataclass(frozen=True)
class PushPrediction:
    """A prediction, poses ``(7,)``/``(N, 7)`` in the world (odom) frame.

    ``object_poses`` best first with ``log_likelihoods``; ``motions`` the object motions
    ``m_b`` (object frame) behind them; the contact used (``link``, ``link_pose``,
    ``robot_pose`` the base pose to start from, ``contact_frame`` ``v^L``,
    ``environment_frames`` ``(k, 7)``); ``initial_object_pose``; ``compute_time`` (s);
    ``covariances`` ``(N, 3, 3)`` of each prediction's final ``(x, y, yaw)`` (m, m, rad)
    when the predictor has a density (None otherwise); ``notes``: short facts about how
    it was made (e.g. which model set predicted); ``familiarity_deficit``: how unfamiliar
    the robot–object contact was (nats, 0 = familiar;
    :meth:`~pioneer_push_predictor.learning.motion.MotionModel.familiarity_deficit`), None
    when the predictor has no such notion; ``density_tail`` ``(weight, scale)``: a share
    ``weight`` of each prediction's density has ``scale`` × its covariance
    (:class:`~pioneer_push_predictor.learning.calibration.DensityCalibration`; weight 0:
    none); ``check_distance``: how far (m, yaw counted as distance) the best prediction
    lies from an independent check of it (a simulation of the shot, by which the density
    was widened), None without one.
    """

    object_poses: FloatArray
    log_likelihoods: FloatArray
    motions: FloatArray
    link: Link
    link_pose: FloatArray
    robot_pose: FloatArray
    initial_object_pose: FloatArray
    contact_frame: FloatArray
    environment_frames: FloatArray
    action: Action
    compute_time: float
    covariances: FloatArray | None = None
    notes: dict[str, str] = field(default_factory=dict)
    familiarity_deficit: float | None = None
    density_tail: tuple[float, float] = (0.0, 1.0)
    check_distance: float | None = None

    def __len__(self) -> int:
        return len(self.object_poses)


def poe_log_likelihood(experts: list[MotionExpert], m_b: FloatArray) -> FloatArray:
    """``(C,)`` Σ_e w_e log M_e(m_b): the product of (tempered, floored) experts in log
    space (:meth:`~pioneer_push_predictor.learning.motion.MotionExpert.floored_log_density`)."""
    total = np.zeros(len(m_b))
    for expert in experts:
        total += expert.weight * expert.floored_log_density(m_b)
    return total


#: Candidates evaluated per block by :class:`ExpertProduct` (its arrays stay in the cache).
POE_BLOCK = 64
#: ``log1p(e^{−2t})`` is added only where ``t`` is below this (above, it is < 1e-26).
LOG1P_CUTOFF = 30.0
#: Exponents below this are clipped before ``exp`` (numpy's underflow path is slow).
MIN_EXPONENT = -700.0
#: An expert's sum of shifted kernels below this is summed again below its true largest
#: kernel (:class:`ExpertProduct`): far below the shift, clipped exponents would count.
MIN_SHIFTED_SUM = 1e-250


def _quat_products_to_matrix() -> FloatArray:
    """``(16, 9)``: rotation matrix entries (row-major, less the identity) as linear
    combinations of the products ``q_i q_j`` of a quaternion's components."""
    at = {c: i for i, c in enumerate("xyzw")}
    entries = (
        ((-2, "yy"), (-2, "zz")), ((2, "xy"), (-2, "wz")), ((2, "xz"), (2, "wy")),
        ((2, "xy"), (2, "wz")), ((-2, "xx"), (-2, "zz")), ((2, "yz"), (-2, "wx")),
        ((2, "xz"), (-2, "wy")), ((2, "yz"), (2, "wx")), ((-2, "xx"), (-2, "yy")),
    )  # fmt: skip
    out = np.zeros((16, 9))
    for k, terms in enumerate(entries):
        for coef, pair in terms:
            out[4 * at[pair[0]] + at[pair[1]], k] = coef
    return out


_QUAT_PRODUCTS_TO_MATRIX = _quat_products_to_matrix()
_IDENTITY_ROW = np.eye(3).reshape(9)


def _rotation_matrices(q: FloatArray) -> FloatArray:
    """``(C, 3, 3)`` rotation matrices of unit quaternions ``(C, 4)``: the values of
    :func:`~pioneer_push_predictor.geometry.quat_to_matrix` in three array operations
    (the ±2 factors and sums of two products are exact in either form)."""
    products = (q[:, :, None] * q[:, None, :]).reshape(-1, 16)
    rows = products @ _QUAT_PRODUCTS_TO_MATRIX
    rows += _IDENTITY_ROW
    return rows.reshape(-1, 3, 3)


def _compose_one(a: FloatArray, b: FloatArray) -> FloatArray:
    """:func:`~pioneer_push_predictor.geometry.compose` of one pose ``a`` ``(7,)`` with
    poses ``b`` ``(C, 7)``: the same operations in the same order (the same values, bit
    for bit), without the general function's checks and broadcasting (the search composes
    once per annealing step)."""
    ax, ay, az, aw = a[3], a[4], a[5], a[6]
    vx, vy, vz = b[:, 0], b[:, 1], b[:, 2]
    out = np.empty(b.shape)
    # a_t + quat_rotate(a_q, b_t): t = 2 (a_xyz × v), then v + w t + a_xyz × t.
    tx = ay * vz - az * vy
    ty = az * vx - ax * vz
    tz = ax * vy - ay * vx
    tx *= 2.0
    ty *= 2.0
    tz *= 2.0
    out[:, 0] = a[0] + (vx + aw * tx + (ay * tz - az * ty))
    out[:, 1] = a[1] + (vy + aw * ty + (az * tx - ax * tz))
    out[:, 2] = a[2] + (vz + aw * tz + (ax * ty - ay * tx))
    bx, by, bz, bw = b[:, 3], b[:, 4], b[:, 5], b[:, 6]
    out[:, 3] = aw * bx + ax * bw + ay * bz - az * by
    out[:, 4] = aw * by - ax * bz + ay * bw + az * bx
    out[:, 5] = aw * bz + ax * by - ay * bx + az * bw
    out[:, 6] = aw * bw - ax * bx - ay * by - az * bz
    return out


class WorkArrays:
    """Two flat work arrays that :class:`ExpertProduct` s share (those of one predictor:
    its products are kept per request, their work arrays need not be), grown as needed."""

    def __init__(self) -> None:
        self._arrays: tuple[FloatArray, FloatArray] = (np.empty(0), np.empty(0))

    def get(self, rows: int, cols: int) -> tuple[FloatArray, FloatArray]:
        """Two contiguous ``(rows, cols)`` views of the arrays (their values left over)."""
        size = rows * cols
        if len(self._arrays[0]) < size:
            self._arrays = (np.empty(size), np.empty(size))
        a, b = self._arrays
        return a[:size].reshape(rows, cols), b[:size].reshape(rows, cols)


class ExpertProduct:
    """``Σ_e log M_e(m_b)`` of a list of experts, all at once: the same values as
    :func:`poe_log_likelihood` (to rounding), several times faster.

    Each expert evaluates its kernels at ``m_v = h ∘ m_b ∘ h⁻¹``. The kernels are moved
    into the object frame once instead: with ``a = R_hᵀ t_h``, ``‖p_v − c_k‖ =
    ‖t_b + a − R_b a − R_hᵀ c_k‖`` and ``⟨q_v, μ_k⟩ = ⟨q_b, q_h* μ_k q_h⟩``. In units of
    each expert's σ, with ``x = (t_b + a − R_b a)/σ`` and ``c_k`` scaled alike,

        log k = log w_k − ½‖x − c_k‖² + s + log1p(e^{−2s}),   s = κ|⟨q_b, μ_k⟩|,

    and ``log w_k − ½‖x − c_k‖² = (log w_k − ½‖c_k‖²) + ⟨x, c_k⟩ − ½‖x‖²``, so a block of
    candidates costs two small matrix products: the position terms from ``[x, 1, −½‖x‖²]``
    per expert, the rotation term for all experts at once. Each expert's log-sum-exp is
    taken below the bound ``M_e = max_k log w_k + κ_e`` that no kernel exceeds (its shift
    sits in the position product: no pass for a maximum, none to subtract it); only a
    candidate whose kernels all lie far below it (sum below :data:`MIN_SHIFTED_SUM`) is
    summed again below its largest kernel. The ``log1p`` term (only for kernels almost
    antipodal to the candidate) is a factor after ``exp``. The kernels of all experts sit
    side by side, unpadded, in work arrays reused from block to block and shared by a
    predictor's products (:class:`WorkArrays`; fresh arrays of this size cost page faults
    on every call).

    With a ``frame`` ``b`` ``(7,)`` it scores world poses ``f`` instead, as the motions
    ``m_b = b⁻¹ ∘ f`` (the search's candidates are world poses: no composition per
    step): the kernels and ``a`` turn with ``b`` once (``‖x‖`` and ``⟨x, c_k⟩`` do not
    change), ``x = (t_f − t_b + R_b a − R_f a)/σ`` and ``⟨q_b* q_f, μ⟩ = ⟨q_f, q_b μ⟩``.
    """

    def __init__(
        self,
        experts: list[MotionExpert],
        frame: ArrayLike | None = None,
        work: WorkArrays | None = None,
    ) -> None:
        h = np.stack([x.h for x in experts])
        h_conj = quat_conjugate(h[:, 3:])
        self._a = quat_rotate(h_conj, h[:, :3])  # (E, 3)
        if frame is None:
            turn = None
            self._offset = self._a  # t + a − R a
        else:
            b = np.asarray(frame, dtype=np.float64).reshape(7)
            turn = b[3:]
            self._offset = quat_rotate(turn, self._a) - b[:3]  # t_f − t_b + R_b a − R_f a
        self._inv_sigma = np.array([1.0 / x.sigma_p for x in experts])
        sizes = np.array([len(x.log_w) for x in experts])
        self._starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        self._ends = self._starts + sizes
        n = int(sizes.sum())
        #: Per expert ``(5, K_e)``: ``[c_kᵀ; log w_k − ½‖c_k‖² − M_e; 1]`` (position terms).
        self._lin: list[FloatArray] = []
        #: ``(E,)`` the experts' bounds ``M_e``.
        self._shift = np.array([np.max(x.log_w) + x.kappa for x in experts])
        #: ``(4, ΣK)``: ``κ_e μ_kᵀ`` of every expert's kernels (rotation terms).
        self._kmu = np.empty((4, n))
        for i, x in enumerate(experts):
            c = quat_rotate(h_conj[i], x.m_pos) * self._inv_sigma[i]
            lin = np.empty((5, len(c)))
            lin[:3] = (c if turn is None else quat_rotate(turn, c)).T
            lin[3] = x.log_w - 0.5 * np.sum(c * c, axis=-1) - self._shift[i]
            lin[4] = 1.0
            self._lin.append(lin)
            mu = quat_multiply(quat_multiply(h_conj[i], x.m_quat), h[i, 3:])
            if turn is not None:
                mu = quat_multiply(turn, mu)
            self._kmu[:, self._starts[i] : self._ends[i]] = (x.kappa * mu).T
        self._weight = np.array([x.weight for x in experts])
        #: ``(E,)`` each expert's floor less ``M_e`` (−veto, −inf for none), or None.
        self._floor = None
        if any(np.isfinite(x.veto) for x in experts):
            self._floor = np.array([-x.veto for x in experts])
        self._const = sum(
            x.weight
            * (gaussian_log_normalizer(x.sigma_p, 3) + log_vmf_normalizer(x.kappa) - LOG_2)
            for x in experts
        )
        self._work = work or WorkArrays()

    def __call__(self, m_b: ArrayLike) -> FloatArray:
        """``(C,)`` PoE log-likelihoods of object motions ``m_b`` ``(C, 7)`` (with a
        ``frame``: of world poses)."""
        m_b = as_float(m_b, 7, "object motions").reshape(-1, 7)
        n_e = len(self._lin)
        rot = _rotation_matrices(m_b[:, 3:])  # (C, 3, 3)
        rotated_a = np.einsum("cij,ej->eci", rot, self._a)
        # [x, 1, −½‖x‖²] per expert and candidate, x = (t_b + a − R_b a)/σ.
        x5 = np.empty((n_e, len(m_b), 5))
        x = x5[..., :3]
        np.add(m_b[None, :, :3], self._offset[:, None, :], out=x)
        x -= rotated_a
        x *= self._inv_sigma[:, None, None]
        x5[..., 3] = 1.0
        np.einsum("eci,eci->ec", x, x, out=x5[..., 4])
        x5[..., 4] *= -0.5
        rows = np.empty((len(m_b), n_e))
        for lo in range(0, len(m_b), POE_BLOCK):
            hi = lo + POE_BLOCK
            rows[lo:hi] = self._block(x5[:, lo:hi], m_b[lo:hi, 3:])
        if self._floor is not None:
            np.logaddexp(rows, self._floor, out=rows)
        rows += self._shift
        out: FloatArray = rows @ self._weight + self._const
        return out

    def _buffers(self, n_c: int) -> tuple[FloatArray, FloatArray]:
        return self._work.get(n_c, self._kmu.shape[1])

    def _block(self, x5: FloatArray, q: FloatArray) -> FloatArray:
        """``(C, E)`` log Σ_k of each expert's kernels less ``M_e``, for ``[x, 1, −½‖x‖²]``
        ``(E, C, 5)`` and quaternions ``q`` ``(C, 4)``."""
        log_k, kd = self._buffers(len(q))
        # log k − M_e of every candidate (rows) and kernel (columns, the experts side by
        # side): the position terms, then κ|⟨q, μ⟩|; all ≤ 0 (to rounding).
        for i, lin in enumerate(self._lin):
            np.matmul(x5[i], lin, out=log_k[:, self._starts[i] : self._ends[i]])
        np.matmul(q, self._kmu, out=kd)
        np.abs(kd, out=kd)
        log_k += kd
        # Exponents far below the bound are clipped (numpy's underflow path is slow).
        np.maximum(log_k, MIN_EXPONENT, out=log_k)
        np.exp(log_k, out=log_k)
        if kd.min() < LOG1P_CUTOFF:  # elsewhere log1p(e^{−2|t|}) < 1e-26
            near = kd < LOG1P_CUTOFF
            log_k[near] *= 1.0 + np.exp(-2.0 * kd[near])
        sums = np.add.reduceat(log_k, self._starts, axis=1)  # (C, E)
        low = sums < MIN_SHIFTED_SUM
        out: FloatArray = np.log(sums)
        if low.any():
            for c, e in zip(*np.nonzero(low), strict=True):
                out[c, e] = self._exact(x5[e, c], kd[c, self._starts[e] : self._ends[e]], e)
        return out

    def _exact(self, x5: FloatArray, kd: FloatArray, e: int) -> float:
        """log Σ_k of expert ``e``'s kernels less ``M_e`` for one candidate (``[x, 1,
        −½‖x‖²]`` ``(5,)``, its ``κ|⟨q, μ⟩|`` ``(K_e,)``), summed below its largest kernel."""
        log_k = x5 @ self._lin[e] + kd
        top = float(log_k.max())
        terms = np.exp(np.maximum(log_k - top, MIN_EXPONENT))
        near = kd < LOG1P_CUTOFF
        terms[near] *= 1.0 + np.exp(-2.0 * kd[near])
        return top + float(np.log(terms.sum()))


class ShotCache:
    """What a predictor computes once per shot (the last features object seen)."""

    def __init__(self) -> None:
        self._entry: tuple[int, dict[Link | str, Any]] | None = None

    def of(self, features: SurfaceFeatures) -> dict[Link | str, Any]:
        """The cache of ``features`` (a new, empty one for other features)."""
        if self._entry is None or self._entry[0] != id(features):
            self._entry = (id(features), {"features": features})  # keeps the id valid
        return self._entry[1]

    def memo(
        self,
        features: SurfaceFeatures,
        kind: str,
        key: Hashable,
        compute: Callable[[], _T],
        limit: int = SHOT_MEMO_LIMIT,
    ) -> _T:
        """``compute()`` once per ``key`` of ``kind`` on ``features`` (at most ``limit``
        keys of a kind are kept per shot, the oldest dropped first)."""
        entries: dict[Hashable, _T] = self.of(features).setdefault(kind, {})
        if key in entries:
            return entries[key]
        value = compute()
        if len(entries) >= limit:
            del entries[next(iter(entries))]
        entries[key] = value
        return value


class PushPredictor:
    """Predicts object poses after a push from one shot's features (the paper's RO+kOE).

    Query densities are cached for the last features object seen (per link).
    """

    def __init__(
        self,
        model: PushModel,
        budget: PredictorBudget = DEFAULT_BUDGET,
        search: str = "se2",
        density: DensityCalibration | None = None,
        shot_cache: ShotCache | None = None,
        contact_choice: str = "density",
        env_veto: float = float("inf"),
    ) -> None:
        """``contact_choice``: how the robot–object contact frame is chosen — ``density``
        (the paper's: the feature the contact model scores highest, found by annealing) or
        ``support`` (where a flat link face touches a convex surface,
        :func:`~pioneer_push_predictor.learning.query.support_contact_frame`);
        ``env_veto``: the object–environment experts' veto (nats,
        :attr:`~pioneer_push_predictor.learning.motion.MotionExpert.veto`; inf: the
        paper's product)."""
        if not env_veto > 0.0:
            msg = f"env_veto must be positive (nats), got {env_veto!r}"
            raise LearningError(msg)
        if search not in SEARCH_SPACES:
            msg = f"search must be one of {SEARCH_SPACES}, got {search!r}"
            raise LearningError(msg)
        if contact_choice not in CONTACT_CHOICES:
            msg = f"contact_choice must be one of {CONTACT_CHOICES}, got {contact_choice!r}"
            raise LearningError(msg)
        self.model = model
        self.budget = budget
        self.search = search
        self.contact_choice = contact_choice
        self.env_veto = float(env_veto)
        #: With a calibration, every prediction carries a covariance (Laplace, calibrated).
        self.density = density
        #: Per-shot results, for the last features object seen: query densities per link
        #: (built when first asked for) and the environment contacts' ``Q^E`` — shared
        #: with the variants of this predictor (:meth:`variant`).
        self._shot = shot_cache or ShotCache()
        #: Products of the experts scored lately, by the experts' ids and the frame (each
        #: entry holds its experts, so no other object can take those ids while it is kept).
        self._products: dict[tuple[object, ...], tuple[tuple[MotionExpert, ...], ExpertProduct]]
        self._products = {}
        #: The work arrays of its products (one pair: a predictor scores one block at a time).
        self._work = WorkArrays()

    def variant(
        self,
        model: PushModel,
        density: DensityCalibration | None,
        env_veto: float | None = None,
    ) -> PushPredictor:
        """A predictor on ``model`` — the same contact models with other motion models or
        bandwidths (e.g. :func:`~pioneer_push_predictor.learning.context_model`) — that
        shares this one's per-shot cache, so a new shot's query densities are built once
        (``env_veto``: None keeps this one's)."""
        if model.contact_models is not self.model.contact_models:
            msg = "a predictor variant must keep the contact models (they shape the cache)"
            raise LearningError(msg)
        return PushPredictor(
            model, self.budget, self.search, density, self._shot, self.contact_choice,
            self.env_veto if env_veto is None else env_veto,
        )  # fmt: skip

    # ------------------------------------------------------------------ query poses

    def query_density(self, features: SurfaceFeatures, link: Link | str) -> QueryDensity:
        """``Q^L`` of ``link`` on ``features`` (seeded by the model's seed; cached)."""
        link = parse_link(link)
        if link not in self.model.contact_models:
            msg = f"the model has no contact model for the {link.value} link"
            raise LearningError(msg)
        cached = self._shot_cache(features)
        if link not in cached:
            cached[link] = build_query_density(
                self.model.contact_models[link], features, self.model.settings.query,
                rng=self.model.seed,
            )  # fmt: skip
        density: QueryDensity = cached[link]
        return density

    def _shot_cache(self, features: SurfaceFeatures) -> dict[Link | str, Any]:
        return self._shot.of(features)

    def _environment_log_q(self, features: SurfaceFeatures) -> tuple[np.ndarray, FloatArray]:
        cached = self._shot_cache(features)
        if "environment" not in cached:
            cached["environment"] = environment_log_q(
                self.model.environment_model, features, self.model.settings.contact
            )
        log_q: tuple[np.ndarray, FloatArray] = cached["environment"]
        return log_q

    def query_poses(self, features: SurfaceFeatures, link: Link | str, n: int) -> QueryPoses:
        """The ``n`` best query poses of ``link`` on ``features``, best first."""
        return self.query_density(features, link).best(n)

    def _best_over_links(self, features: SurfaceFeatures) -> list[QueryPoses]:
        """The best query pose of every link that has one on ``features``.

        A link with no reachable pose on this object (e.g. the front link on a shot that
        shows only a narrow edge) is skipped; only when no link has one is it an error.
        """
        found, reasons = [], []
        for lk in self.model.contact_models:
            try:
                found.append(self.query_poses(features, lk, 1))
            except LearningError as err:
                reasons.append(f"{lk.value}: {err}")
        if not found:
            msg = "no link has a query pose on this object (" + "; ".join(reasons) + ")"
            raise LearningError(msg)
        return found

    # ------------------------------------------------------------------ prediction

    def predict(
        self,
        features: SurfaceFeatures,
        action: ActionLike,
        *,
        link: Link | str | None = None,
        link_pose: ArrayLike | None = None,
        num_env_contacts: int = 0,
        num_predictions: int | None = None,
        rng: RngLike = None,
        centre: ArrayLike | None = None,
        contact_index: int | None = None,
    ) -> PushPrediction:
        """Predict the object's final pose for ``action`` pushed with ``link``.

        ``link=None`` picks the best query pose over all links; ``link_pose`` (world) pushes
        from that pose instead of the best query pose (then ``link`` is required).
        ``centre`` ``(3,)``: the object's centre, when known better than the features tell
        (the context models use it); ``contact_index``: the feature to use as contact frame
        instead of annealing over the query density (the error budget's contact oracle).
        """
        t0 = time.perf_counter()
        gen = as_generator(rng)
        action = Action(*map(float, action))
        if num_env_contacts < 0:
            msg = f"num_env_contacts must be >= 0, got {num_env_contacts}"
            raise LearningError(msg)
        keep = self.budget.keep if not num_predictions else int(num_predictions)
        if link_pose is None:
            if link is not None:
                best = [self.query_poses(features, link, 1)]
            else:
                best = self._best_over_links(features)
            choice = max(best, key=lambda q: q.log_q[0])
            link = choice.link
            pose: FloatArray = choice.link_poses[0]
        else:
            if link is None:
                msg = "a given link pose needs its link (front or side)"
                raise LearningError(msg)
            link = parse_link(link)
            pose = as_float(link_pose, 7, "link pose").reshape(7)
        experts, env_frames, cf = self.experts(
            features, action, link, pose, num_env_contacts, gen, centre, contact_index
        )
        b = features.object_pose
        motions, loglik = self._search(experts, b, gen)
        order = np.argsort(-loglik, kind="stable")[:keep]
        motions, loglik = motions[order], loglik[order]
        finals = compose(b, motions)
        covariances = None
        tail = (0.0, 1.0)
        deficit = experts[0].deficit
        if self.density is not None:
            trained = trained_exactly(self.model.motion_models, link, action, MotionKind.ROBOT)
            covariances = self.density.apply(
                self._laplace(experts, b, finals), deficit, None if trained else action
            )
            tail = self.density.tail
        return PushPrediction(
            finals,
            loglik,
            motions,
            link,
            pose,
            base_pose_from_link(pose, link),
            b.copy(),
            cf.frame,
            env_frames,
            action,
            time.perf_counter() - t0,
            covariances,
            familiarity_deficit=deficit,
            density_tail=tail,
        )

    def _laplace(
        self, experts: list[MotionExpert], b: FloatArray, finals: FloatArray
    ) -> FloatArray:
        """``(K, 3, 3)`` Laplace covariances of the PoE over final ``(x, y, yaw)``."""
        yaw_b = float(yaw_from_quat(b[3:]))
        poe = self._product(experts, b)

        def log_likelihood(xyyaw: FloatArray) -> FloatArray:
            poses = np.empty((len(xyyaw), 7))
            poses[:, :2] = xyyaw[:, :2]
            poses[:, 2] = b[2]
            poses[:, 3:] = quat_multiply(quat_from_yaw(xyyaw[:, 2] - yaw_b), b[3:])
            return poe(poses)

        modes = np.column_stack([finals[:, :2], yaw_from_quat(finals[:, 3:])])
        return laplace_covariances(log_likelihood, modes)

    def experts(
        self,
        features: SurfaceFeatures,
        action: Action,
        link: Link,
        link_pose: FloatArray,
        num_env_contacts: int,
        rng: np.random.Generator,
        centre: ArrayLike | None = None,
        contact_index: int | None = None,
    ) -> tuple[list[MotionExpert], FloatArray, ContactFrame]:
        """The experts of one push: the robot–object expert at the contact frame chosen
        for ``link_pose`` and ``num_env_contacts`` object–environment experts at frames
        drawn from ``Q^E``; also the environment frames ``(k, 7)`` and the contact frame.
        Each expert's :meth:`~MotionExpert.log_density` scores object motions ``m_b``
        relative to ``features.object_pose``."""
        settings = self.model.settings
        b = features.object_pose
        link_pose = as_float(link_pose, 7, "link pose").reshape(7)
        contact_model = self.model.contact_models[link]
        if contact_index is None:
            candidates = self._shot.memo(
                features, "contact candidates",
                (link, link_pose.tobytes(), settings.query, settings.contact),
                lambda: contact_candidates(contact_model, features, link_pose, settings.query,
                                           settings.contact),
            )  # fmt: skip
            cf = contact_frame_by(
                self.contact_choice, contact_model, features, link_pose, settings.query,
                settings.contact, rng, candidates,
            )  # fmt: skip
        else:
            cf = contact_frame_at(contact_model, features, link_pose, contact_index)
        ro = find_motion_model(self.model.motion_models, link, action, MotionKind.ROBOT)
        if centre is not None:
            centre = np.asarray(centre, dtype=np.float64).reshape(3)
        elif ro.context_sigma is not None:
            centre = self._object_centre(features)
        context = None if centre is None else robot_context(cf.frame, centre)
        experts = [self._expert(features, ro, cf.u, cf.r, relative(cf.frame, b), context)]
        env_frames = np.zeros((0, 7))
        if num_env_contacts:
            oe = find_motion_model(self.model.motion_models, link, action, MotionKind.ENVIRONMENT)
            ef = sample_environment_frames(
                self.model.environment_model, features, num_env_contacts, settings.contact, rng,
                log_q=self._environment_log_q(features),
            )  # fmt: skip
            env_frames = ef.frames
            contexts = [None] * len(ef)
            if oe.context_sigma is not None:
                centre = self._object_centre(features) if centre is None else centre
                contexts = list(environment_context(ef.frames, centre, link_pose))
            for i in range(len(ef)):
                h = relative(ef.frames[i], b)
                experts.append(self._expert(features, oe, ef.u[i], ef.r[i], h, contexts[i],
                                            self.env_veto))  # fmt: skip
        return experts, env_frames, cf

    def _object_centre(self, features: SurfaceFeatures) -> FloatArray:
        """The features' centre (:func:`object_centre`, once per shot)."""
        centre: FloatArray = self._shot.memo(features, "centre", None,
                                             lambda: object_centre(features))  # fmt: skip
        return centre

    def _expert(
        self,
        features: SurfaceFeatures,
        model: MotionModel | MotionModelAt,
        u: FloatArray,
        r: FloatArray,
        h: FloatArray,
        context: FloatArray | None,
        veto: float = float("inf"),
    ) -> MotionExpert:
        """``model.expert(u, r, h, cap, context)`` with its ``veto``, once per shot and
        argument values."""
        cap = self.budget.max_expert_kernels
        # A model at an untrained action is made afresh per request: key by its source.
        owner = model.model if isinstance(model, MotionModelAt) else model
        key = (id(owner), model.kind, model.action, u.tobytes(), r.tobytes(), h.tobytes(), cap,
               None if context is None else np.asarray(context).tobytes(), veto)  # fmt: skip

        def make() -> MotionExpert:
            expert = model.expert(u, r, h, cap, context)
            return expert if veto == float("inf") else replace(expert, veto=veto)

        kept: tuple[object, MotionExpert] = self._shot.memo(
            features, "experts", key, lambda: (owner, make())
        )
        if kept[0] is not owner:  # another model at a reused address
            return make()
        return kept[1]

    # ------------------------------------------------------------------ search

    def _search(
        self, experts: list[MotionExpert], b: FloatArray, gen: np.random.Generator
    ) -> tuple[FloatArray, FloatArray]:
        """Candidates (object motions ``(C, 7)``) and their PoE log-likelihoods."""
        bud = self.budget
        n_c, n_s = bud.candidates, bud.samples_per_candidate
        n = n_c * n_s
        # Samples from the mixture of the experts (equal shares), SE(3).
        share = np.array_split(np.arange(n), len(experts))
        samples = np.empty((n, 7))
        for expert, idx in zip(experts, share, strict=True):
            samples[idx] = expert.sample(len(idx), gen)
        samples = samples[gen.permutation(n)]
        finals = compose(b, samples)  # object poses after the push (world)
        if self.search == "se2":
            finals = self._lift_planar(finals, b)
        poe = self._product(experts, b)  # scores world poses f as m_b = b⁻¹ ∘ f
        loglik = poe(finals).reshape(n_c, n_s)
        pick = np.argmax(loglik, axis=1)
        state = finals.reshape(n_c, n_s, 7)[np.arange(n_c), pick]
        score = loglik[np.arange(n_c), pick]
        for t in np.linspace(bud.t_start, bud.t_end, bud.iterations):
            proposal = self._perturb(state, t, gen)
            new = poe(proposal)
            delta = new - score
            with np.errstate(over="ignore"):
                accept = (delta >= 0.0) | (
                    gen.uniform(size=n_c) < np.exp(np.minimum(delta, 0.0) / (bud.accept_scale * t))
                )
            state = np.where(accept[:, None], proposal, state)
            score = np.where(accept, new, score)
        return _compose_one(inverse(b), state), score

    def _product(self, experts: list[MotionExpert], frame: FloatArray) -> ExpertProduct:
        """The :class:`ExpertProduct` of ``experts`` on world poses about ``frame`` (the
        object's pose; built once per sequence of experts and frame: the search's is reused
        by the Laplace covariances, and by later requests whose experts come from the
        shot's cache)."""
        key = (*map(id, experts), np.asarray(frame, dtype=np.float64).tobytes())
        kept = self._products.pop(key, None)
        if kept is None:
            kept = (tuple(experts), ExpertProduct(experts, frame, self._work))
            if len(self._products) >= PRODUCT_MEMO_LIMIT:
                del self._products[next(iter(self._products))]
        self._products[key] = kept  # the newest last
        return kept[1]

    @staticmethod
    def _lift_planar(finals: FloatArray, b: FloatArray) -> FloatArray:
        """Project world object poses on SE(2) about ``b``: keep x, y and the yaw change,
        restore ``b``'s height and tilt."""
        turn = quat_multiply(finals[:, 3:], quat_conjugate(b[3:]))
        yaw = yaw_from_quat(turn)
        out = np.empty_like(finals)
        out[:, :2] = finals[:, :2]
        out[:, 2] = b[2]
        out[:, 3:] = quat_multiply(quat_from_yaw(yaw), b[3:])
        return out

    def _perturb(self, state: FloatArray, t: float, gen: np.random.Generator) -> FloatArray:
        bud = self.budget
        out = state.copy()
        step = bud.step_translation * t
        kappa = bud.step_kappa / (t * t)
        if self.search == "se2":
            out[:, :2] += gen.normal(size=(len(state), 2)) * step
            half = 0.5 * (gen.normal(size=len(state)) * (2.0 / np.sqrt(kappa)))
            # quat_multiply(quat_from_yaw(dyaw), q) with the yaw quaternion's zero x, y
            # terms left out (the same values: adding a zero product changes nothing).
            sz, cw = np.sin(half), np.cos(half)
            x, y, z, w = state[:, 3], state[:, 4], state[:, 5], state[:, 6]
            out[:, 3] = cw * x - sz * y
            out[:, 4] = cw * y + sz * x
            out[:, 5] = cw * z + sz * w
            out[:, 6] = cw * w - sz * z
        else:
            out[:, :3] += gen.normal(size=(len(state), 3)) * step
            delta = sample_vmf_about_identity(kappa, len(state), gen)
            out[:, 3:] = quat_multiply(delta, state[:, 3:])
        return out


def object_displacement(prediction: PushPrediction) -> FloatArray:
    """World motions ``W`` ``(N, 7)``, ``predicted = W ∘ initial``: apply them to a true pose."""
    return compose(prediction.object_poses, inverse(prediction.initial_object_pose))
