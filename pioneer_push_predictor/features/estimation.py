"""Normals, curvature descriptor, feature frames, object pose; :func:`extract_features`.

Curvature descriptor (scale, stated once)
-----------------------------------------
``r = (r1, r2)`` is PCL's ``PrincipalCurvaturesEstimation`` statistic, **not** a curvature
in 1/m: the neighbours' normals (within ``curvature_radius`` ρ) are projected on the
tangent plane ``I − n nᵀ``; r1 ≥ r2 are the two largest eigenvalues of the covariance of
those projections (sum of outer products divided by the neighbour count), and the
principal direction (the feature's x axis) is r1's eigenvector. It is dimensionless (the
variance of unit vectors), in [0, 1). For a surface with true principal curvatures κ1, κ2
sampled uniformly over a disc of radius ρ, ``r_i ≈ (κ_i ρ)² / 4``:

- plane: r1 ≈ r2 ≈ 0 (only noise);
- cylinder of radius R: r1 ≈ ρ² / (4 R²), r2 ≈ 0, x around the axis (circumferential);
- sphere of radius R: r1 ≈ r2 ≈ ρ² / (4 R²), x arbitrary in the tangent plane.

:func:`curvature_from_descriptor` inverts that for intuition (κ ≈ 2 √r / ρ).

Feature frames: z = normal oriented towards the camera (outward for a convex object seen
from outside), x = principal direction orthogonalised against z, y = z × x (right-handed).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from pioneer_push_predictor.features.errors import FeaturesError
from pioneer_push_predictor.features.params import FeatureParams, Subsampling
from pioneer_push_predictor.features.segmentation import segment_object
from pioneer_push_predictor.features.types import SurfaceFeatures
from pioneer_push_predictor.geometry import make_pose, matrix_to_quat
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.rng import RngLike, as_generator

#: Below this norm a projected direction is degenerate and a fallback axis is used.
_MIN_AXIS_NORM = 1e-6


def curvature_from_descriptor(r: ArrayLike, radius: float) -> FloatArray:
    """Approximate principal curvatures (1/m) from the descriptor: ``κ ≈ 2 √r / ρ``."""
    return 2.0 * np.sqrt(np.maximum(np.asarray(r, dtype=np.float64), 0.0)) / radius


class Neighbourhoods:
    """Radius neighbourhoods of a cloud (each point its own neighbour) as index pairs.

    One ``query_pairs`` at the largest radius; smaller radii are cut from its distances.
    Sums over neighbourhoods are ``bincount`` s over the pairs (no Python loops).
    """

    def __init__(self, points: FloatArray, max_radius: float) -> None:
        self.points = points
        pairs = cKDTree(points).query_pairs(max_radius, output_type="ndarray")
        self._i, self._j = pairs[:, 0], pairs[:, 1]
        self._d2 = np.sum((points[self._i] - points[self._j]) ** 2, axis=1)

    def sums(
        self, values: FloatArray, radius: float, weights: FloatArray | None = None
    ) -> FloatArray:
        """``(N, C)``: per point, the (weighted) sum of ``values`` ``(N, C)`` within ``radius``."""
        sel = self._d2 <= radius * radius
        i, j = self._i[sel], self._j[sel]
        n = len(self.points)
        weighted = values if weights is None else values * weights[:, None]
        out = weighted.copy()
        for c in range(values.shape[1]):
            out[:, c] += np.bincount(i, weights=weighted[j, c], minlength=n)
            out[:, c] += np.bincount(j, weights=weighted[i, c], minlength=n)
        return out


def _moments(
    hood: Neighbourhoods, values: FloatArray, radius: float, weights: FloatArray | None = None
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per point: neighbour count, mean ``(N, 3)`` and covariance ``(N, 3, 3)`` of ``values``.

    The covariance is the sum of outer products of centred values divided by the count.
    """
    iu = np.triu_indices(3)
    columns = np.concatenate(
        [np.ones((len(values), 1)), values, values[:, iu[0]] * values[:, iu[1]]], axis=1
    )
    sums = hood.sums(columns, radius, weights)
    count = sums[:, 0]
    safe = np.maximum(count, 1.0)
    mean = sums[:, 1:4] / safe[:, None]
    second = np.empty((len(sums), 3, 3))
    second[:, iu[0], iu[1]] = sums[:, 4:] / safe[:, None]
    second[:, iu[1], iu[0]] = second[:, iu[0], iu[1]]
    cov = second - mean[:, :, None] * mean[:, None, :]
    return count, mean, cov


def estimate_normals(
    hood: Neighbourhoods, viewpoint: FloatArray, params: FeatureParams
) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """PCA normals ``(N, 3)`` towards ``viewpoint``, neighbourhood centroids, validity.

    Neighbourhood: points within ``normal_radius``; valid with ``>= min_neighbours``.
    """
    points = hood.points
    origin = points.mean(axis=0)
    count, mean, cov = _moments(hood, points - origin, params.normal_radius)
    _, vecs = np.linalg.eigh(cov)
    normals = vecs[:, :, 0]
    flip = np.sum(normals * (viewpoint - points), axis=1) < 0.0
    normals[flip] *= -1.0
    return normals, mean + origin, count >= params.min_neighbours


def principal_curvatures(
    hood: Neighbourhoods,
    normals: FloatArray,
    normal_ok: np.ndarray,
    queries: np.ndarray,
    params: FeatureParams,
) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """Descriptor ``(Q, 2)`` (r1 ≥ r2), principal directions ``(Q, 3)`` and validity.

    PCL's statistic at the points ``queries`` (indices): the covariance of the neighbours'
    normals projected on the tangent plane, ``P C P`` with ``P = I − n nᵀ`` and ``C`` the
    covariance of the raw neighbour normals (projection is linear, so this is exact). Only
    neighbours with a valid normal count.
    """
    weights = normal_ok.astype(np.float64)
    count, _, cov = _moments(hood, normals, params.curvature_radius, weights)
    count, cov = count[queries], cov[queries]
    n = normals[queries]
    proj = np.eye(3) - n[:, :, None] * n[:, None, :]
    vals, vecs = np.linalg.eigh(proj @ cov @ proj)
    r = np.clip(vals[:, [2, 1]], 0.0, None)
    return r, vecs[:, :, 2], count >= params.min_neighbours


def feature_frames(normals: FloatArray, directions: FloatArray) -> FloatArray:
    """Unit quaternions ``(N, 4)`` of frames z = normal, x = direction ⟂ z, y = z × x."""
    z = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    x = directions - np.sum(directions * z, axis=1, keepdims=True) * z
    norm = np.linalg.norm(x, axis=1)
    bad = norm < _MIN_AXIS_NORM
    if bad.any():  # any axis ⟂ z: cross with the world axis least aligned with z
        helper = np.eye(3)[np.argmin(np.abs(z[bad]), axis=1)]
        x[bad] = np.cross(helper, z[bad])
        norm[bad] = np.linalg.norm(x[bad], axis=1)
    x /= norm[:, None]
    y = np.cross(z, x)
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    x = np.cross(y, z)
    return matrix_to_quat(np.stack([x, y, z], axis=-1))


def farthest_point_indices(points: FloatArray, count: int, rng: RngLike) -> np.ndarray:
    """Greedy farthest-point sample of ``count`` indices (all if fewer points)."""
    n = len(points)
    if count >= n:
        return np.arange(n)
    gen = as_generator(rng)
    x, y, z = (np.ascontiguousarray(points[:, k]) for k in range(3))
    chosen = np.empty(count, dtype=np.int64)
    chosen[0] = gen.integers(n)
    dist = np.full(n, np.inf)
    tmp = np.empty(n)
    acc = np.empty(n)
    for i in range(count):
        if i:
            chosen[i] = dist.argmax()
        c = chosen[i]
        np.subtract(x, x[c], out=acc)
        np.multiply(acc, acc, out=acc)
        np.subtract(y, y[c], out=tmp)
        acc += tmp * tmp
        np.subtract(z, z[c], out=tmp)
        acc += tmp * tmp
        np.minimum(dist, acc, out=dist)
    return chosen


#: Points closer than this (m) to their centroid's vertical line give no horizontal axis.
DEGENERATE_EXTENT = 1e-9


def estimate_object_pose(
    points: ArrayLike, up: ArrayLike | None = (0.0, 0.0, 1.0), reference_x: ArrayLike = (1, 0, 0)
) -> FloatArray:
    """The paper's §V-B object pose ``(7,)``: centroid and covariance eigenvectors.

    With ``up`` (default odom +z, for objects resting on the ground) z = ``up`` and x is the
    major eigenvector of the covariance of the points projected on the plane ⟂ ``up``;
    with ``up=None`` the axes are the 3-D eigenvectors, x major, z minor. Signs are made
    consistent: x · ``reference_x`` ≥ 0 (z · up > 0 with ``up``), y = z × x.
    """
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 3 or not np.isfinite(pts).all():
        msg = f"object pose needs >= 3 finite points (N, 3), got shape {pts.shape}"
        raise FeaturesError(msg)
    centroid = pts.mean(axis=0)
    centred = pts - centroid
    ref = np.asarray(reference_x, dtype=np.float64)
    if up is None:
        _, vecs = np.linalg.eigh(centred.T @ centred)
        x, z = vecs[:, 2], vecs[:, 0]
    else:
        z = np.asarray(up, dtype=np.float64)
        z = z / np.linalg.norm(z)
        flat = centred - np.outer(centred @ z, z)
        if not np.any(np.linalg.norm(flat, axis=1) > DEGENERATE_EXTENT):
            msg = (
                f"object pose needs points spread across the plane ⟂ up (more than "
                f"{DEGENERATE_EXTENT:g} m), got {len(pts)} points on one vertical line"
            )
            raise FeaturesError(msg)
        _, vecs = np.linalg.eigh(flat.T @ flat)
        x = vecs[:, 2] - (vecs[:, 2] @ z) * z
        x /= np.linalg.norm(x)
    if x @ ref < 0.0:
        x = -x
    y = np.cross(z, x)
    y /= np.linalg.norm(y)
    x = np.cross(y, z)
    return make_pose(centroid, matrix_to_quat(np.stack([x, y, z], axis=-1)))


def extract_features(
    points_optical: ArrayLike,
    camera_pose_odom: ArrayLike,
    params: FeatureParams | None = None,
    rng: RngLike = None,
    stamp: float = 0.0,
) -> SurfaceFeatures:
    """Surface features of the object in one depth shot, in ``odom``.

    ``points_optical``: ``(H, W, 3)`` organized or ``(N, 3)`` cloud in the camera's optical
    frame (m), NaN allowed. ``camera_pose_odom``: ``(7,)`` ``odom_T_optical``.
    Raises :class:`FeaturesError` saying what was wrong (empty, nothing valid, no ground,
    no object, too few points for normals).
    """
    params = FeatureParams() if params is None else params
    gen = as_generator(rng)
    camera_pose = np.asarray(camera_pose_odom, dtype=np.float64)
    seg = segment_object(points_optical, camera_pose, params, gen)
    obj = seg.object_points
    hood = Neighbourhoods(obj, max(params.normal_radius, params.curvature_radius))
    normals, centroids, normal_ok = estimate_normals(hood, camera_pose[:3], params)
    candidates = np.flatnonzero(normal_ok)
    if len(candidates) == 0:
        msg = f"object has {len(obj)} points but none with >= {params.min_neighbours} neighbours"
        raise FeaturesError(msg)
    if params.subsampling is Subsampling.FARTHEST_POINT:
        pick = farthest_point_indices(obj[candidates], params.num_features, gen)
    else:
        count = min(params.num_features, len(candidates))
        pick = np.sort(gen.choice(len(candidates), count, replace=False))
    queries = candidates[pick]
    r, directions, ok = principal_curvatures(hood, normals, normal_ok, queries, params)
    queries, r, directions = queries[ok], r[ok], directions[ok]
    if len(queries) == 0:
        msg = "no feature has enough neighbours with normals for the curvature descriptor"
        raise FeaturesError(msg)
    n = normals[queries]
    # On the tangent plane through the neighbourhood centroid: removes most axial noise.
    positions = obj[queries] - np.sum((obj[queries] - centroids[queries]) * n, axis=1)[:, None] * n
    poses = make_pose(positions, feature_frames(n, directions))
    object_pose = estimate_object_pose(obj, up=seg.ground.normal)
    return SurfaceFeatures(poses, r, object_pose, obj, float(stamp))
