"""Object segmentation: valid points → ROI → ground plane (RANSAC) → the object's cluster.

Pure numpy/scipy (measured faster than open3d's ``segment_plane``/``cluster_dbscan`` on
these sizes, see ``bench/bench_features.py``) and seeded through ``rng``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from pioneer_push_predictor.features.errors import FeaturesError
from pioneer_push_predictor.features.params import FeatureParams
from pioneer_push_predictor.geometry import quat_rotate, quat_to_matrix
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.rng import RngLike, as_generator

#: Plane normals of RANSAC samples shorter than this (collinear triples) are skipped.
_MIN_CROSS = 1e-9


class Plane(NamedTuple):
    """``normal · p = offset``; ``normal`` unit, pointing up (odom +z side)."""

    normal: FloatArray
    offset: float

    def height(self, points: FloatArray) -> FloatArray:
        return points @ self.normal - self.offset


class Segmentation(NamedTuple):
    """What :func:`segment_object` found (all ``odom``)."""

    object_points: FloatArray  # (M, 3) voxel centroids of the object's cluster
    ground: Plane
    num_valid: int  # finite points within the depth limits
    num_clusters: int


def valid_points(points_optical: ArrayLike, params: FeatureParams) -> FloatArray:
    """``(N, 3)`` finite points of an ``(H, W, 3)`` or ``(N, 3)`` cloud within depth limits.

    The dtype is kept (float32 clouds stay float32 until the object is cut out).
    """
    pts = np.asarray(points_optical)
    if pts.ndim not in (2, 3) or pts.shape[-1] != 3:
        msg = f"cloud must have shape (H, W, 3) or (N, 3), got {pts.shape}"
        raise FeaturesError(msg)
    pts = pts.reshape(-1, 3)
    if len(pts) == 0:
        msg = "cloud is empty (0 points)"
        raise FeaturesError(msg)
    z = pts[:, 2]
    with np.errstate(invalid="ignore"):
        keep = np.isfinite(pts).all(axis=1) & (z >= params.min_depth) & (z <= params.max_depth)
    if not keep.any():
        finite = int(np.isfinite(pts).all(axis=1).sum())
        msg = (
            f"no valid point: {finite} of {len(pts)} points are finite, none with depth in "
            f"[{params.min_depth}, {params.max_depth}] m"
        )
        raise FeaturesError(msg)
    out: FloatArray = pts[keep]
    return out


def crop_roi(
    points_odom: FloatArray, camera_pose: FloatArray, params: FeatureParams
) -> np.ndarray:
    """Mask of the points (``odom``) in the region of interest ahead of the camera."""
    origin = camera_pose[:3]
    forward = quat_rotate(camera_pose[3:], np.array([0.0, 0.0, 1.0]))
    heading = np.array([forward[0], forward[1], 0.0])
    norm = np.linalg.norm(heading)
    if norm < 1e-6:
        msg = "camera looks straight up or down: no 'ahead' for the region of interest"
        raise FeaturesError(msg)
    heading /= norm
    lateral = np.array([-heading[1], heading[0], 0.0])
    axes = np.stack([heading, lateral], axis=1).astype(points_odom.dtype)
    planar = points_odom @ axes - (origin @ axes).astype(points_odom.dtype)
    z = points_odom[:, 2]
    return (
        (planar[:, 0] >= params.roi_min_ahead)
        & (planar[:, 0] <= params.roi_max_ahead)
        & (np.abs(planar[:, 1]) <= params.roi_half_width)
        & (z >= params.roi_min_height)
        & (z <= params.roi_max_height)
    )


def fit_ground_plane(points: FloatArray, params: FeatureParams, rng: RngLike) -> Plane:
    """RANSAC plane with normal within ``plane_max_tilt`` of +z, refined by least squares."""
    gen = as_generator(rng)
    if len(points) < 3:
        msg = f"only {len(points)} points in the region of interest: cannot find the ground"
        raise FeaturesError(msg)
    sample = points
    if len(points) > params.plane_sample_points:
        sample = points[gen.choice(len(points), params.plane_sample_points, replace=False)]
    idx = gen.integers(0, len(sample), size=(params.plane_iterations, 3))
    a, b, c = sample[idx[:, 0]], sample[idx[:, 1]], sample[idx[:, 2]]
    normals = np.cross(b - a, c - a)
    lengths = np.linalg.norm(normals, axis=1)
    good = lengths > _MIN_CROSS
    normals = normals[good] / lengths[good, None]
    normals *= np.where(normals[:, 2] < 0.0, -1.0, 1.0)[:, None]
    offsets = np.sum(normals * a[good], axis=1)
    upright = normals[:, 2] >= np.cos(params.plane_max_tilt)
    normals, offsets = normals[upright], offsets[upright]
    if len(normals) == 0:
        msg = "no ground plane: no RANSAC sample gave a near-horizontal plane"
        raise FeaturesError(msg)
    inliers = np.abs(sample @ normals.T - offsets) < params.plane_threshold
    counts = inliers.sum(axis=0)
    best = int(np.argmax(counts))
    if counts[best] < params.plane_min_inlier_fraction * len(sample):
        msg = (
            f"no ground plane: the best near-horizontal plane has {counts[best]} of "
            f"{len(sample)} sampled points within {params.plane_threshold} m"
        )
        raise FeaturesError(msg)
    support = sample[inliers[:, best]]
    centroid = support.mean(axis=0)
    _, vecs = np.linalg.eigh(np.cov((support - centroid).T))
    normal = vecs[:, 0] * (1.0 if vecs[2, 0] >= 0.0 else -1.0)
    return Plane(normal, float(normal @ centroid))


def voxel_downsample(points: FloatArray, voxel_size: float) -> FloatArray:
    """Centroid of the points in each occupied voxel of edge ``voxel_size`` (m)."""
    if len(points) == 0:
        return points
    keys = np.floor(points / voxel_size).astype(np.int64)
    keys -= keys.min(axis=0)
    dims = keys.max(axis=0) + 1
    flat = (keys[:, 0] * dims[1] + keys[:, 1]) * dims[2] + keys[:, 2]
    _, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)
    sums = np.zeros((len(counts), 3))
    for k in range(3):
        sums[:, k] = np.bincount(inverse, weights=points[:, k], minlength=len(counts))
    return sums / counts[:, None]


def euclidean_clusters(points: FloatArray, tolerance: float) -> tuple[int, np.ndarray]:
    """Connected components of the ``tolerance``-neighbourhood graph: (count, labels)."""
    pairs = cKDTree(points).query_pairs(tolerance, output_type="ndarray")
    n = len(points)
    graph = coo_matrix((np.ones(len(pairs), dtype=np.int8), (pairs[:, 0], pairs[:, 1])), (n, n))
    count, labels = connected_components(graph, directed=False)
    return int(count), labels


def segment_object(
    points_optical: ArrayLike, camera_pose: FloatArray, params: FeatureParams, rng: RngLike
) -> Segmentation:
    """The object in front of the camera, its ground plane removed, in ``odom``.

    The chosen cluster is the one nearest (centroid, horizontally) to the camera among those
    with at least ``min_cluster_points`` voxels.
    """
    camera_pose = np.asarray(camera_pose, dtype=np.float64)
    if camera_pose.shape != (7,) or not np.isfinite(camera_pose).all():
        msg = f"camera pose must be a finite (7,) pose, got shape {camera_pose.shape}"
        raise FeaturesError(msg)
    local = valid_points(points_optical, params)
    rotation = quat_to_matrix(camera_pose[3:]).astype(local.dtype)
    odom = local @ rotation.T + camera_pose[:3].astype(local.dtype)
    in_roi = crop_roi(odom, camera_pose, params)
    roi, depth = odom[in_roi], local[in_roi, 2]
    plane = fit_ground_plane(roi, params, rng)
    clearance = params.ground_clearance + params.ground_clearance_per_m2 * depth**2
    above = roi[plane.height(roi) > clearance]
    if len(above) == 0:
        msg = "no object: every point in the region of interest is ground"
        raise FeaturesError(msg)
    voxels = voxel_downsample(above.astype(np.float64), params.voxel_size)
    count, labels = euclidean_clusters(voxels, params.cluster_tolerance)
    sizes = np.bincount(labels, minlength=count)
    big = np.flatnonzero(sizes >= params.min_cluster_points)
    if len(big) == 0:
        msg = (
            f"no object: {len(voxels)} points above the ground, largest cluster "
            f"{int(sizes.max())} < min_cluster_points {params.min_cluster_points}"
        )
        raise FeaturesError(msg)
    centroids = np.stack([voxels[labels == k].mean(axis=0) for k in big])
    dist = np.linalg.norm(centroids[:, :2] - camera_pose[:2], axis=1)
    chosen = big[int(np.argmin(dist))]
    return Segmentation(voxels[labels == chosen], plane, len(local), int(count))
