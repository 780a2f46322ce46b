"""Benchmark: full 640×480 synthetic Kinect cloud → surface features, one core.

    PYTHONPATH=. python bench/bench_features.py [--repeats 20] [--out bench/results/features.json]

Reports median and spread (seconds) of :func:`extract_features` on a cylinder and a cube
shot, plus the segmentation stages against open3d's ``segment_plane`` / ``cluster_dbscan``
on the same points (pinned to one thread), and writes JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from pioneer_push_predictor.features import FeatureParams, extract_features
from pioneer_push_predictor.features.segmentation import (
    crop_roi,
    euclidean_clusters,
    fit_ground_plane,
    valid_points,
    voxel_downsample,
)
from pioneer_push_predictor.features.synthetic import (
    Box,
    Cylinder,
    Scene,
    SyntheticKinect,
)
from pioneer_push_predictor.geometry import quat_to_matrix


def _timed(fn, repeats: int) -> dict:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    samples = np.asarray(times)
    return {
        "median_s": float(np.median(samples)),
        "p10_s": float(np.percentile(samples, 10)),
        "p90_s": float(np.percentile(samples, 90)),
        "repeats": repeats,
    }


def _open3d_stages(roi: np.ndarray, above: np.ndarray, params: FeatureParams, repeats: int):
    import open3d as o3d

    o3d.utility.random.seed(0)
    pcd_roi = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(roi))
    voxels = voxel_downsample(above, params.voxel_size)
    pcd_obj = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(voxels))
    return {
        "open3d_segment_plane_full_roi": _timed(
            lambda: pcd_roi.segment_plane(params.plane_threshold, 3, params.plane_iterations),
            repeats,
        ),
        "open3d_voxel_down_sample": _timed(
            lambda: o3d.geometry.PointCloud(o3d.utility.Vector3dVector(above)).voxel_down_sample(
                params.voxel_size
            ),
            repeats,
        ),
        "open3d_cluster_dbscan": _timed(
            lambda: pcd_obj.cluster_dbscan(params.cluster_tolerance, 1, print_progress=False),
            repeats,
        ),
    }


def _bench_case(shape, kinect, params: FeatureParams, repeats: int, with_open3d: bool) -> dict:
    camera = kinect.camera_pose()
    cloud = kinect.render(Scene((shape,)), rng=0)
    feats = extract_features(cloud, camera, params, rng=0)
    case: dict[str, Any] = {
        "cloud_points": int(np.isfinite(cloud[..., 2]).sum()),
        "object_points": len(feats.points),
        "features": len(feats),
        "extract_features": _timed(lambda: extract_features(cloud, camera, params, 0), repeats),
    }
    # The segmentation's stages on the same points, for the open3d comparison.
    local = valid_points(cloud, params)
    odom = local @ quat_to_matrix(camera[3:]).T.astype(local.dtype) + camera[:3]
    mask = crop_roi(odom, camera, params)
    roi = odom[mask].astype(np.float64)
    plane = fit_ground_plane(roi, params, 0)
    clearance = params.ground_clearance + params.ground_clearance_per_m2 * local[mask, 2] ** 2
    above = roi[plane.height(roi) > clearance]
    voxels = voxel_downsample(above, params.voxel_size)
    case["ours_fit_ground_plane"] = _timed(lambda: fit_ground_plane(roi, params, 0), repeats)
    case["ours_voxel_downsample"] = _timed(
        lambda: voxel_downsample(above, params.voxel_size), repeats
    )
    case["ours_euclidean_clusters"] = _timed(
        lambda: euclidean_clusters(voxels, params.cluster_tolerance), repeats
    )
    if with_open3d:
        case.update(_open3d_stages(roi, above, params, repeats))
    med = case["extract_features"]["median_s"]
    case["clouds_per_second"] = 1.0 / med
    case["features_per_second"] = len(feats) / med
    return case


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--out", type=Path, default=Path("bench/results/features.json"))
    parser.add_argument("--no-open3d", action="store_true", help="skip the open3d comparison")
    args = parser.parse_args()

    params = FeatureParams()
    kinect = SyntheticKinect()
    results: dict = {"params": {k: str(v) for k, v in vars(params).items()}, "cases": {}}
    cases = {"cylinder_r0.1_at_1m": Cylinder(), "cube_0.2_at_1m_yaw0.5": Box(yaw=0.5)}
    for name, shape in cases.items():
        case = _bench_case(shape, kinect, params, args.repeats, not args.no_open3d)
        results["cases"][name] = case
        ms = {k: round(1e3 * v["median_s"], 1) for k, v in case.items() if isinstance(v, dict)}
        print(f"{name}: {case['object_points']} object points, {case['features']} features; "
              f"median ms: {ms}")  # fmt: skip
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=2))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
