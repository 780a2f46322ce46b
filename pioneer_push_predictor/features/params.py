"""Named, documented parameters of feature extraction (defaults: a Kinect at 0.5–2 m).

All lengths in metres, angles in radians. The defaults suit the project's camera
(:mod:`pioneer_push_predictor.camera`: 640×480, f = 575.8 px, axial noise
σ_z = 1.2 mm + 1.9 mm·(z − 0.4)²): at 1.3 m a pixel spans ≈ 2.3 mm and σ_z ≈ 2.7 mm.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from enum import Enum

from pioneer_push_predictor.features.errors import FeaturesError


class Subsampling(Enum):
    """How the object's points are thinned to ``num_features`` feature positions."""

    #: Greedy farthest-point sampling: even coverage, deterministic given the start point.
    FARTHEST_POINT = "farthest_point"
    #: Uniform random choice among the (already voxel-thinned) object points.
    RANDOM = "random"


@dataclass(frozen=True)
class FeatureParams:
    """Everything :func:`~pioneer_push_predictor.features.extract_features` can be tuned by."""

    #: Points with optical depth z outside [min_depth, max_depth] are dropped first.
    min_depth: float = 0.5
    max_depth: float = 2.5
    #: Region of interest in front of the camera, on the ground: distance ahead of the
    #: camera's ground projection along its horizontal viewing direction, lateral half-width,
    #: and the height band (odom z) in which the ground and objects are searched.
    roi_min_ahead: float = 0.1
    roi_max_ahead: float = 2.5
    roi_half_width: float = 1.0
    roi_min_height: float = -0.3
    roi_max_height: float = 1.0

    #: Ground RANSAC: inlier distance, iterations, points it runs on (strided subsample) and
    #: the largest tilt of the plane's normal from odom +z it accepts.
    plane_threshold: float = 0.01
    plane_iterations: int = 100
    plane_sample_points: int = 4000
    plane_max_tilt: float = 0.35
    #: Minimum fraction of the ROI's sampled points that must be ground inliers.
    plane_min_inlier_fraction: float = 0.1
    #: Points less than ``ground_clearance + ground_clearance_per_m2 · depth²`` above the
    #: plane are ground (≈ 3σ of the depth noise at that depth, plus margin).
    ground_clearance: float = 0.012
    ground_clearance_per_m2: float = 0.003

    #: Voxel edge of the early downsampling of the non-ground points (centroid per voxel).
    voxel_size: float = 0.007
    #: Euclidean clustering: points closer than this are in one cluster.
    cluster_tolerance: float = 0.02
    #: Clusters with fewer (voxel) points are noise, not objects.
    min_cluster_points: int = 100

    #: PCA normal neighbourhood radius (≈ 50 voxel points on a surface at the defaults).
    normal_radius: float = 0.02
    #: Radius of the neighbourhood whose normals give the curvature descriptor (ρ).
    curvature_radius: float = 0.025
    #: Fewer neighbours than this: no normal/curvature there, the point is not a feature.
    min_neighbours: int = 8

    #: How many features to return (fewer if the object has fewer points) and how.
    num_features: int = 500
    subsampling: Subsampling = Subsampling.FARTHEST_POINT

    def __post_init__(self) -> None:
        positive = (
            "max_depth", "roi_max_ahead", "roi_half_width", "plane_threshold",
            "voxel_size", "cluster_tolerance", "normal_radius", "curvature_radius",
        )  # fmt: skip
        for name in positive:
            if not getattr(self, name) > 0.0:
                msg = f"FeatureParams.{name} must be > 0, got {getattr(self, name)}"
                raise FeaturesError(msg)
        counts = (
            "plane_iterations", "plane_sample_points", "min_cluster_points", "min_neighbours",
            "num_features",
        )  # fmt: skip
        for name in counts:
            value = getattr(self, name)
            if not isinstance(value, int) or value < 1:
                msg = f"FeatureParams.{name} must be an integer >= 1, got {value!r}"
                raise FeaturesError(msg)
        if not 0.0 <= self.min_depth < self.max_depth:
            msg = f"need 0 <= min_depth < max_depth, got {self.min_depth}, {self.max_depth}"
            raise FeaturesError(msg)
        if self.roi_min_height >= self.roi_max_height:
            msg = "need roi_min_height < roi_max_height"
            raise FeaturesError(msg)
        if self.min_neighbours < 3:
            msg = f"need min_neighbours >= 3, got {self.min_neighbours}"
            raise FeaturesError(msg)
        if not isinstance(self.subsampling, Subsampling):
            try:
                object.__setattr__(self, "subsampling", Subsampling(self.subsampling))
            except ValueError as err:
                choices = ", ".join(s.value for s in Subsampling)
                msg = f"subsampling must be one of {choices}, got {self.subsampling!r}"
                raise FeaturesError(msg) from err

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))
