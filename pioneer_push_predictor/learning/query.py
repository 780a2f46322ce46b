"""Query densities (paper §IV-B; sampling recipe: docs/method.md) on a new object's features.

:func:`build_query_density` generates weighted link poses ``s`` similar to the contacts of a
robot–object :class:`~pioneer_push_predictor.learning.contact.ContactModel`, keeps those the
planar Pioneer can take (:func:`project_to_reachable`, :func:`collides_with_object`) and
approximates ``Q^L(s)`` by kernels on them. :func:`choose_contact_frame` picks the feature
frame ``v^L`` maximising ``Q^L`` for a chosen link pose by simulated annealing, and
:func:`sample_environment_frames` draws ``N_E`` frames from ``Q^E(v)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.density import GaussianBlock, ProductKDE, QuaternionBlock
from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.geometry import (
    compose,
    make_pose,
    pose_to_se2,
    quat_from_yaw,
    quat_rotate,
    quat_to_matrix,
    relative,
)
from pioneer_push_predictor.geometry.se3 import FloatArray, as_float
from pioneer_push_predictor.learning.contact import (
    ContactModel,
    ContactSettings,
    EnvironmentContactModel,
    LinkContactModel,
)
from pioneer_push_predictor.learning.errors import LearningError, NoContactError
from pioneer_push_predictor.learning.frames import contact_frames, ground_frames
from pioneer_push_predictor.rng import RngLike, as_generator
from pioneer_push_predictor.robot import (
    BODY_FRONT,
    BODY_REAR,
    BODY_SIZE,
    LINK_Z_CENTRE,
    LINKS,
    Link,
    base_pose_from_link,
    distance_to_link_face,
)

#: r1 below this counts as flat in the rotation-about-normal recipe (descriptor units).
FLAT_R1 = 1e-9


@dataclass(frozen=True)
class QuerySettings:
    """How query densities are built and searched.

    ``n_kernels``: feasible link-pose kernels wanted; ``curvature_cutoff``: model kernels
    farther than this many σ_r in any descriptor dimension get weight 0; ``max_widenings``:
    times the curvature bandwidth is doubled when no feature matches before giving up;
    ``max_rounds``: sampling rounds before giving up on feasibility; ``max_shift`` (m) and
    ``max_tilt`` (rad): how far the reachability projection may move a pose;
    ``collision_tolerance`` (m): penetration of object points into the robot's footprint
    that still counts as touching; ``max_collision_points``: object points used by the
    2-D collision test (evenly strided); ``frame_sa_iterations``: annealing steps of
    :func:`choose_contact_frame`; ``frame_search_widenings``: doublings of the receptive
    field when no feature lies near the link face.
    """

    n_kernels: int = 1000
    curvature_cutoff: float = 5.0
    max_widenings: int = 6
    max_rounds: int = 20
    max_shift: float = 0.05
    max_tilt: float = np.deg2rad(30.0)
    collision_tolerance: float = 0.005
    max_collision_points: int = 400
    frame_sa_iterations: int = 60
    frame_search_widenings: int = 4


def project_to_reachable(
    link_poses: ArrayLike, settings: QuerySettings | None = None
) -> tuple[FloatArray, np.ndarray]:
    """Project link poses ``(N, 7)`` onto the Pioneer's reachable set.

    Reachable: link origin at height ``LINK_Z_CENTRE``, link upright (its z = world z),
    yaw that of the link x axis' ground projection. Returns the projected poses and a mask
    of those that moved at most ``max_shift`` and whose x axis was tilted at most
    ``max_tilt`` from the ground plane.
    """
    settings = settings or QuerySettings()
    poses = as_float(link_poses, 7, "link poses").reshape(-1, 7)
    x_axis = quat_to_matrix(poses[:, 3:])[:, :, 0]
    tilt = np.arcsin(np.clip(np.abs(x_axis[:, 2]), 0.0, 1.0))
    yaw = np.arctan2(x_axis[:, 1], x_axis[:, 0])
    position = poses[:, :3].copy()
    shift = np.abs(position[:, 2] - LINK_Z_CENTRE)
    position[:, 2] = LINK_Z_CENTRE
    projected = make_pose(position, quat_from_yaw(yaw))
    ok = (tilt <= settings.max_tilt) & (shift <= settings.max_shift)
    return projected, ok


def _footprint_rectangles() -> FloatArray:
    """``(R, 5)`` footprint rectangles in ``base_link``: centre x, y, yaw, half length, half width.

    The body box and every bumper plate (plates occupy ``x ∈ [−thickness, 0]`` of their frame).
    """
    rects = [[0.5 * (BODY_FRONT - BODY_REAR), 0.0, 0.0, 0.5 * BODY_SIZE[0], 0.5 * BODY_SIZE[1]]]
    for geometry in LINKS.values():
        t, w = geometry.size[0], geometry.size[1]
        x, y, yaw = pose_to_se2(compose(geometry.base_T_link, make_pose([-0.5 * t, 0.0, 0.0])))
        rects.append([x, y, yaw, 0.5 * t, 0.5 * w])
    return np.array(rects)


_RECTS = _footprint_rectangles()


def _footprint_box() -> FloatArray:
    """``(2, 2)`` [[x_min, y_min], [x_max, y_max]] in ``base_link`` around every rectangle."""
    rows = []
    for rx, ry, ryaw, hx, hy in _RECTS:
        c, s = np.cos(ryaw), np.sin(ryaw)
        for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            rows.append([rx + c * sx * hx - s * sy * hy, ry + s * sx * hx + c * sy * hy])
    corners = np.array(rows)
    return np.stack([corners.min(axis=0), corners.max(axis=0)])


_BOX = _footprint_box()


def collides_with_object(
    link_poses: ArrayLike,
    link: Link | str,
    points: ArrayLike,
    settings: QuerySettings | None = None,
) -> np.ndarray:
    """``(N,)`` mask: the robot with ``link`` at ``link_poses`` overlaps the object's points.

    2-D test (the robot is planar): object points ``(M, 3)`` (world) projected on the
    ground against the body box and every bumper plate, each shrunk by
    ``collision_tolerance`` so that touching is not colliding.
    """
    settings = settings or QuerySettings()
    poses = as_float(link_poses, 7, "link poses").reshape(-1, 7)
    pts = as_float(points, 3, "object points").reshape(-1, 3)
    if len(pts) == 0 or len(poses) == 0:
        return np.zeros(len(poses), dtype=bool)
    stride = max(1, int(np.ceil(len(pts) / settings.max_collision_points)))
    pts = pts[::stride, :2]
    bx, by, byaw = pose_to_se2(base_pose_from_link(poses, link)).T
    cb, sb = np.cos(byaw), np.sin(byaw)
    out = np.zeros(len(poses), dtype=bool)
    # Poses in chunks whose (poses × points) arrays stay in the cache.
    chunk = max(1, COLLISION_CHUNK_PAIRS // len(pts))
    for lo in range(0, len(poses), chunk):
        part = slice(lo, lo + chunk)
        out[part] = _collides(pts, bx[part], by[part], cb[part], sb[part],
                              settings.collision_tolerance)  # fmt: skip
    return out


#: (pose, point) pairs per chunk of :func:`collides_with_object`.
COLLISION_CHUNK_PAIRS = 32_768


def _collides(
    pts: FloatArray, bx: FloatArray, by: FloatArray, cb: FloatArray, sb: FloatArray, tol: float
) -> np.ndarray:
    """``(N,)``: do ground points ``(M, 2)`` fall in the footprint at base poses
    ``(bx, by)`` with heading cosines/sines ``(cb, sb)`` (rectangles shrunk by ``tol``)?"""
    # The points in each base frame once (N, M); each rectangle is then a fixed 2-D
    # rotation of those (no trigonometry per pose and rectangle).
    dx = pts[None, :, 0] - bx[:, None]
    dy = pts[None, :, 1] - by[:, None]
    px = cb[:, None] * dx + sb[:, None] * dy
    py = -sb[:, None] * dx + cb[:, None] * dy
    out = np.zeros(len(bx), dtype=bool)
    # Only points inside the footprint's bounding box (shrunk or grown with the
    # rectangles, plus a margin: a tilted rectangle grown by g = -tol > 0 reaches g·√2
    # beyond the box, the grown box only g) can lie in a rectangle: the rectangles test
    # those (pose, point) pairs alone, not every point per pose.
    lo, hi = _BOX[0] + tol, _BOX[1] - tol
    margin = BOX_MARGIN + max(0.0, -tol)
    near = (px > lo[0] - margin) & (px < hi[0] + margin)
    near &= py > lo[1] - margin
    near &= py < hi[1] + margin
    pose_i, point_i = np.nonzero(near)
    qx, qy = px[pose_i, point_i], py[pose_i, point_i]
    for rx, ry, ryaw, hx, hy in _RECTS:
        c, s = np.cos(ryaw), np.sin(ryaw)
        ex, ey = qx - rx, qy - ry
        lx = np.abs(c * ex + s * ey)
        ly = np.abs(-s * ex + c * ey)
        hit = (lx < hx - tol) & (ly < hy - tol)
        out[pose_i[hit]] = True
        rest = ~out[pose_i]
        pose_i, qx, qy = pose_i[rest], qx[rest], qy[rest]
        if len(pose_i) == 0:
            break
    return out


#: Margin (m) of the pair filter of :func:`_collides` around the footprint's bounding box:
#: far above rounding, so no point of a rectangle falls outside it.
BOX_MARGIN = 1e-6


@dataclass(frozen=True)
class QueryDensity:
    """``Q^L(s)``: weighted kernels on feasible link poses of one object.

    ``link_poses``: ``(K, 7)`` world poses (reachable, collision-free); ``log_weights``:
    ``(K,)`` (normalised); ``feature_index``: ``(K,)`` the feature each kernel came from;
    ``sigma_p``/``kappa``: kernel bandwidths (the contact model's).
    """

    link: Link
    link_poses: FloatArray
    log_weights: FloatArray
    feature_index: np.ndarray
    sigma_p: float
    kappa: float

    @cached_property
    def density(self) -> ProductKDE:
        blocks = (
            GaussianBlock(self.link_poses[:, :3], self.sigma_p),
            QuaternionBlock(self.link_poses[:, 3:], self.kappa),
        )
        return ProductKDE(blocks, self.log_weights)

    def log_q(self, link_poses: ArrayLike) -> FloatArray:
        """``(N,)`` log ``Q^L(s)`` of link poses ``(N, 7)``."""
        s = as_float(link_poses, 7, "link poses").reshape(-1, 7)
        return self.density.log_density(s[:, :3], s[:, 3:])

    def sample(self, n: int, rng: RngLike = None) -> QueryPoses:
        """``n`` distinct kernels drawn in proportion to their weights (training contacts,
        test contacts of the paper's protocol), ordered best first."""
        gen = as_generator(rng)
        n = min(n, len(self.link_poses))
        pick = gen.choice(len(self.link_poses), size=n, replace=False,
                          p=np.exp(self.log_weights))  # fmt: skip
        log_q = self.log_q(self.link_poses[pick])
        order = np.argsort(-log_q, kind="stable")
        poses = self.link_poses[pick[order]]
        return QueryPoses(self.link, poses, base_pose_from_link(poses, self.link), log_q[order])

    @cached_property
    def kernel_log_q(self) -> FloatArray:
        """``(K,)`` log ``Q^L`` at every kernel's own pose (computed once per density; the
        values of :meth:`log_q` on :attr:`link_poses`)."""
        return self.density.log_density_at_kernels()

    @cached_property
    def _ranking(self) -> np.ndarray:
        return np.argsort(-self.kernel_log_q, kind="stable")

    def best(self, n: int) -> QueryPoses:
        """The ``n`` kernels with the highest ``Q^L``, best first, with their base poses."""
        log_q = self.kernel_log_q
        order = self._ranking[:n]
        poses = self.link_poses[order]
        return QueryPoses(self.link, poses, base_pose_from_link(poses, self.link), log_q[order])


@dataclass(frozen=True)
class QueryPoses:
    """Query link poses, best first: link and base poses ``(N, 7)``, ``log_q`` ``(N,)``."""

    link: Link
    link_poses: FloatArray
    base_poses: FloatArray
    log_q: FloatArray

    def __len__(self) -> int:
        return len(self.link_poses)


def _curvature_log_weights(
    r_query: FloatArray, model: ContactModel, sigma_r: FloatArray, cutoff: float
) -> FloatArray:
    """``(B, K)`` log of ``w_k exp(−Σ_j (r_j − r_kj)²/σ_j²)``, ``−inf`` beyond the cut-off.

    Dimension by dimension (the same sums as over a ``(B, K, d)`` array, in order).
    """
    total = inside = None
    for j in range(r_query.shape[1]):
        z = (r_query[:, j, None] - model.r[None, :, j]) / sigma_r[j]
        near = np.abs(z) <= cutoff
        z *= z
        total = z if total is None else np.add(total, z, out=total)
        inside = near if inside is None else np.logical_and(inside, near, out=inside)
    assert total is not None and inside is not None
    with np.errstate(divide="ignore"):
        logw = np.log(model.weights)[None, :] - total
    return np.where(inside, logw, -np.inf)


def _rotation_about_normal(r: FloatArray, gen: np.random.Generator) -> FloatArray:
    """Step 4 of the query density (docs/method.md):
    ``α ~ N(μ, π·exp(−100((r1 − r2)/r1)²))``, ``μ ∈ {0, π}``."""
    r1 = np.maximum(r[:, 0], FLAT_R1)
    spread = np.pi * np.exp(-100.0 * ((r[:, 0] - r[:, 1]) / r1) ** 2)
    spread = np.where(r[:, 0] <= FLAT_R1, np.pi, spread)
    mu = np.where(gen.uniform(size=len(r)) < 0.5, 0.0, np.pi)
    return mu + gen.normal(size=len(r)) * spread


def build_query_density(
    model: LinkContactModel,
    features: SurfaceFeatures,
    settings: QuerySettings | None = None,
    rng: RngLike = None,
) -> QueryDensity:
    """``Q^L`` of robot–object contact ``model`` on ``features`` (docs/method.md).

    Raises :class:`LearningError` when no feature resembles the model's even after
    ``max_widenings`` doublings of the curvature bandwidth, or when no generated pose is
    reachable and collision-free.
    """
    settings = settings or QuerySettings()
    if not isinstance(model, LinkContactModel):
        msg = "a link query density needs a robot–object contact model"
        raise LearningError(msg)
    if len(features) == 0:
        msg = "the object has no surface features"
        raise LearningError(msg)
    gen = as_generator(rng)
    frames = contact_frames(features.poses)
    sigma_r = np.asarray(model.sigma_r, dtype=np.float64)
    poses, log_w, index = [], [], []
    widenings = 0
    have = 0
    per_feature = None  # each feature's kernel weights for the current σ_r (rows are reused)
    for _ in range(settings.max_rounds):
        need = settings.n_kernels - have
        if need <= 0:
            break
        batch = max(2 * need, 64)
        pick = gen.integers(len(features), size=batch)
        if per_feature is None:
            per_feature = _curvature_log_weights(features.curvatures, model, sigma_r,
                                                 settings.curvature_cutoff)  # fmt: skip
            feature_max = per_feature.max(axis=1)
            # Each feature's kernel probabilities, their sum and cumulative distribution,
            # row by row once per feature (not once per draw of it: the same values).
            cdf = np.zeros_like(per_feature)
            total_f = np.zeros(len(features))
            ok_f = np.isfinite(feature_max)
            if ok_f.any():
                p = np.exp(per_feature[ok_f] - feature_max[ok_f, None])
                total_f[ok_f] = p.sum(axis=1)
                cdf[ok_f] = np.cumsum(p, axis=1) / total_f[ok_f, None]
        row_max = feature_max[pick]
        matched = np.isfinite(row_max)
        if not matched.any():
            if widenings >= settings.max_widenings:
                msg = (
                    f"no feature of the object resembles the {model.link.value} contact model "
                    f"even with the curvature bandwidth widened {2**widenings}×"
                )
                raise LearningError(msg)
            sigma_r = 2.0 * sigma_r
            widenings += 1
            per_feature = None
            continue
        pick, row_max = pick[matched], row_max[matched]
        total = total_f[pick]
        kernel = np.minimum(
            (cdf[pick] < gen.uniform(size=(len(pick), 1))).sum(axis=1), cdf.shape[1] - 1
        )
        alpha = _rotation_about_normal(features.curvatures[pick], gen)
        spin = make_pose(np.zeros(3), quat_from_yaw(alpha))
        s = compose(compose(frames[pick], spin), model.u[kernel])
        projected, ok = project_to_reachable(s, settings)
        ok[ok] = ~collides_with_object(projected[ok], model.link, features.points, settings)
        take = np.flatnonzero(ok)[:need]
        poses.append(projected[take])
        log_w.append(np.log(total[take]) + row_max[take])
        index.append(pick[take])
        have += len(take)
    if have == 0:
        msg = (
            f"no reachable, collision-free {model.link.value} link pose found on the object "
            f"after {settings.max_rounds} rounds"
        )
        raise LearningError(msg)
    return QueryDensity(
        model.link,
        np.concatenate(poses),
        np.concatenate(log_w) - np.logaddexp.reduce(np.concatenate(log_w)),
        np.concatenate(index),
        model.sigma_p,
        model.kappa,
    )


@dataclass(frozen=True)
class ContactFrame:
    """A feature chosen as contact frame: ``index`` into the features, ``frame`` ``(7,)``
    (world contact frame ``v``), ``u`` ``(7,)`` the body relative to it, ``r`` ``(2,)``,
    ``log_q`` its score."""

    index: int
    frame: FloatArray
    u: FloatArray
    r: FloatArray
    log_q: float


@dataclass(frozen=True)
class ContactCandidates:
    """The features a link pose may touch and their scores: what
    :func:`choose_contact_frame` computes before its annealing (a function of the contact
    model, the features and the link pose alone, so it can be kept per shot).

    ``index`` ``(M,)`` into the features; ``frames``/``u`` ``(M, 7)`` their contact frames
    and the link pose relative to them; ``score`` ``(M,)`` log ``C^L(u, r)``;
    ``distances`` ``(M, M)`` between their positions and ``extent`` the largest extent of
    those positions along an axis (the annealing's neighbourhoods).
    """

    index: np.ndarray
    frames: FloatArray
    u: FloatArray
    score: FloatArray
    distances: FloatArray
    extent: float


def contact_candidates(
    model: LinkContactModel,
    features: SurfaceFeatures,
    link_pose: ArrayLike,
    settings: QuerySettings | None = None,
    contact_settings: ContactSettings | None = None,
) -> ContactCandidates:
    """The candidate contact frames of link pose ``s``: the features within the
    receptive field of the link face (doubled up to ``frame_search_widenings`` times when
    none is), scored by ``C^L(v⁻¹ ∘ s, r_v)``."""
    settings = settings or QuerySettings()
    contact_settings = contact_settings or ContactSettings()
    if not isinstance(model, LinkContactModel):
        msg = "choosing a link contact frame needs a robot–object contact model"
        raise LearningError(msg)
    link_pose = as_float(link_pose, 7, "link pose")
    d = distance_to_link_face(features.positions, link_pose, model.link)
    radius = contact_settings.receptive_field
    for _ in range(settings.frame_search_widenings + 1):
        cand = np.flatnonzero(d <= radius)
        if len(cand):
            break
        radius *= 2.0
    else:
        msg = (
            f"no feature lies within {radius * 50:.1f} cm of the {model.link.value} link's "
            "face: the link does not touch the object"
        )
        raise LearningError(msg)
    frames = contact_frames(features.poses[cand])
    u = relative(frames, link_pose)
    score = model.log_density(u, features.curvatures[cand])
    positions = features.positions[cand]
    distances = np.linalg.norm(positions[None, :, :] - positions[:, None, :], axis=-1)
    extent = float(np.max(np.ptp(positions, axis=0))) or 1.0
    return ContactCandidates(cand, frames, u, score, distances, extent)


def choose_contact_frame(
    model: LinkContactModel,
    features: SurfaceFeatures,
    link_pose: ArrayLike,
    settings: QuerySettings | None = None,
    contact_settings: ContactSettings | None = None,
    rng: RngLike = None,
    candidates: ContactCandidates | None = None,
) -> ContactFrame:
    """``v^L``: the feature maximising ``Q^L(v) ∝ C^L(v⁻¹ ∘ s, r_v)`` for link pose ``s``.

    Candidates are :func:`contact_candidates` (pass them as ``candidates`` to reuse them
    for the same model, features, link pose and settings); simulated annealing walks over
    them, proposing neighbours within a radius that shrinks with the temperature, and
    keeps the best seen.
    """
    settings = settings or QuerySettings()
    gen = as_generator(rng)
    if candidates is None:
        candidates = contact_candidates(model, features, link_pose, settings, contact_settings)
    c = candidates
    best = _anneal_discrete(c.score, c.distances, c.extent, settings.frame_sa_iterations, gen)
    j = c.index[best]
    return ContactFrame(int(j), c.frames[best].copy(), c.u[best].copy(),
                        features.curvatures[j], float(c.score[best]))  # fmt: skip


#: Candidates whose inward normal lies within this angle (rad) of the most push-aligned
#: one's count as the support point's (:func:`support_contact_frame`).
SUPPORT_ANGLE = float(np.deg2rad(2.0))


def support_contact_frame(
    model: LinkContactModel,
    features: SurfaceFeatures,
    link_pose: ArrayLike,
    candidates: ContactCandidates,
) -> ContactFrame:
    """The candidate where a flat link face pushing along its x axis touches a convex
    surface: among the ``candidates`` whose inward normal lies within
    :data:`SUPPORT_ANGLE` of the one most aligned with the push, the one the contact model
    scores highest.

    On a round surface the likeliest feature under the contact model
    (:func:`choose_contact_frame`) may lie beside the touched point, its normal turned
    from the push by 10–25° on the validation cylinders, and a motion learned in the
    contact frame turns with it; on a flat face every candidate's normal is the same, and
    the two choices differ only in the annealing's randomness.
    """
    pose = as_float(link_pose, 7, "link pose").reshape(7)
    c = candidates
    push = quat_rotate(pose[3:], np.array([1.0, 0.0, 0.0]))
    inward = -quat_rotate(c.frames[:, 3:], np.array([0.0, 0.0, 1.0]))
    align = inward @ push
    near = np.flatnonzero(align >= np.cos(np.arccos(np.clip(align.max(), -1.0, 1.0))
                                          + SUPPORT_ANGLE))  # fmt: skip
    best = int(near[np.argmax(c.score[near])])
    return contact_frame_at(model, features, pose, int(c.index[best]))


#: How a robot–object contact frame is chosen (:func:`contact_frame_by`): ``density``,
#: the paper's (:func:`choose_contact_frame`), or ``support`` (:func:`support_contact_frame`).
CONTACT_CHOICES = ("density", "support")


def contact_frame_by(
    choice: str,
    model: LinkContactModel,
    features: SurfaceFeatures,
    link_pose: ArrayLike,
    settings: QuerySettings | None = None,
    contact_settings: ContactSettings | None = None,
    rng: RngLike = None,
    candidates: ContactCandidates | None = None,
) -> ContactFrame:
    """The contact frame of link pose ``s`` as ``choice`` (:data:`CONTACT_CHOICES`) says,
    over ``candidates`` (:func:`contact_candidates` when not given)."""
    if candidates is None:
        candidates = contact_candidates(model, features, link_pose, settings, contact_settings)
    if choice == "support":
        return support_contact_frame(model, features, link_pose, candidates)
    return choose_contact_frame(model, features, link_pose, settings, contact_settings, rng,
                                candidates)  # fmt: skip


def contact_frame_at(
    model: LinkContactModel, features: SurfaceFeatures, link_pose: ArrayLike, index: int
) -> ContactFrame:
    """The contact frame at feature ``index`` for link pose ``s`` (no search)."""
    if not isinstance(model, LinkContactModel):
        msg = "a link contact frame needs a robot–object contact model"
        raise LearningError(msg)
    if not 0 <= index < len(features):
        msg = f"feature index {index} is not one of the {len(features)} features"
        raise LearningError(msg)
    link_pose = as_float(link_pose, 7, "link pose")
    frame = contact_frames(features.poses[index : index + 1])
    u = relative(frame, link_pose)
    score = model.log_density(u, features.curvatures[index : index + 1])
    return ContactFrame(int(index), frame[0], u[0], features.curvatures[index], float(score[0]))


def nearest_contact_index(features: SurfaceFeatures, link_pose: ArrayLike, link: Link) -> int:
    """The feature nearest to the centre of ``link``'s face at ``link_pose`` among those on
    the face (within twice the nearest distance to the face plane): where the link
    really touches."""
    link_pose = as_float(link_pose, 7, "link pose").reshape(7)
    d = distance_to_link_face(features.positions, link_pose, link)
    near = np.flatnonzero(d <= max(2.0 * float(d.min()), 0.01))
    centre = link_pose[:3]
    return int(near[np.argmin(np.linalg.norm(features.positions[near] - centre, axis=1))])


def _anneal_discrete(
    score: FloatArray,
    distances: FloatArray,
    extent: float,
    iterations: int,
    gen: np.random.Generator,
) -> int:
    """Simulated annealing over candidates (docs/method.md schedule) with pairwise
    distances ``distances`` ``(n, n)`` and proposal radius ``t · extent``; index of the best
    seen."""
    n = len(score)
    if n == 1:
        return 0
    state = int(gen.integers(n))
    best = state
    # The same steps as one t at a time: radii and temperatures by the same products,
    # scores as Python floats (the same IEEE differences, without numpy's scalar calls).
    temps = np.linspace(1.0, 0.1, max(iterations, 1))
    radii = temps * extent
    scales = 0.05 * temps
    values = np.asarray(score, dtype=np.float64).tolist()
    for i in range(len(temps)):
        near = np.flatnonzero(distances[state] <= radii[i])
        proposal = int(near[gen.integers(len(near))])
        delta = values[proposal] - values[state]
        if delta >= 0.0 or gen.uniform() < np.exp(delta / scales[i]):
            state = proposal
            if values[state] > values[best]:
                best = state
    return best


@dataclass(frozen=True)
class EnvironmentFrames:
    """``N_E`` object–environment contact frames: ``index`` ``(N,)`` into the features,
    ``frames`` ``(N, 7)`` world contact frames ``v^E``, ``u`` ``(N, 7)`` ground frames relative
    to them, ``r`` ``(N, 2)``."""

    index: np.ndarray
    frames: FloatArray
    u: FloatArray
    r: FloatArray

    def __len__(self) -> int:
        return len(self.index)


def environment_log_q(
    model: EnvironmentContactModel,
    features: SurfaceFeatures,
    contact_settings: ContactSettings | None = None,
) -> tuple[np.ndarray, FloatArray]:
    """Candidate feature indices and their log ``Q^E(v)`` (unnormalised).

    ``Q^E(v_j) ∝ Σ_k w_k N(r_j | r_k) N(z(v_j ∘ u_k) | ground)``: the curvature match of
    feature ``j`` with kernel ``k``, times how well kernel ``k``'s ground frame placed at
    ``v_j`` lands on the actual ground (σ = the model's σ_p). Only features within twice
    the environment cut-off of the ground are candidates.
    """
    cs = contact_settings or ContactSettings()
    cand = np.flatnonzero(np.abs(features.positions[:, 2] - cs.ground_z) < 2.0 * cs.env_cutoff)
    if len(cand) == 0:
        return cand, np.zeros(0)
    frames = contact_frames(features.poses[cand])
    ground = compose(frames[:, None, :], model.u[None, :, :])[..., 2] - cs.ground_z
    z = (features.curvatures[cand][:, None, :] - model.r[None]) / model.sigma_r
    logk = (
        np.log(model.weights)[None] - 0.5 * np.sum(z * z, -1) - 0.5 * (ground / model.sigma_p) ** 2
    )
    return cand, np.logaddexp.reduce(logk, axis=1)


def sample_environment_frames(
    model: EnvironmentContactModel,
    features: SurfaceFeatures,
    n: int,
    contact_settings: ContactSettings | None = None,
    rng: RngLike = None,
    log_q: tuple[np.ndarray, FloatArray] | None = None,
) -> EnvironmentFrames:
    """Draw ``n`` distinct frames from ``Q^E(v)`` (:func:`environment_log_q`; pass its
    result as ``log_q`` to reuse it for the same model, features and settings)."""
    cs = contact_settings or ContactSettings()
    if not isinstance(model, EnvironmentContactModel):
        msg = "environment frames need the object–environment contact model"
        raise LearningError(msg)
    if n == 0:
        return EnvironmentFrames(np.zeros(0, int), np.zeros((0, 7)), np.zeros((0, 7)),
                                 np.zeros((0, 2)))  # fmt: skip
    gen = as_generator(rng)
    cand, log_qv = environment_log_q(model, features, cs) if log_q is None else log_q
    if len(cand) < n:
        msg = (
            f"only {len(cand)} features lie near the ground; cannot draw {n} object–environment "
            "contacts (is the object's lower part visible?)"
        )
        raise NoContactError(msg)
    p = np.exp(log_qv - log_qv.max())
    p /= p.sum()
    n_positive = int(np.count_nonzero(p))
    pick = gen.choice(len(cand), size=n, replace=n > n_positive, p=p)
    index = cand[pick]
    frames = contact_frames(features.poses[index])
    u = relative(frames, ground_frames(features.poses[index], cs.ground_z))
    return EnvironmentFrames(index, frames, u, features.curvatures[index])
