"""Surface features from a single depth shot (paper §III-A); pure core.

Main entry: :func:`extract_features` (cloud in the optical frame + camera pose in ``odom``
→ :class:`SurfaceFeatures` in ``odom``) and :func:`estimate_object_pose` (paper §V-B).
The curvature descriptor's scale is documented in :mod:`.estimation`.
"""

from pioneer_push_predictor.features.errors import FeaturesError
from pioneer_push_predictor.features.estimation import (
    curvature_from_descriptor,
    estimate_normals,
    estimate_object_pose,
    extract_features,
    farthest_point_indices,
    feature_frames,
    principal_curvatures,
)
from pioneer_push_predictor.features.params import FeatureParams, Subsampling
from pioneer_push_predictor.features.segmentation import (
    Plane,
    Segmentation,
    fit_ground_plane,
    segment_object,
    voxel_downsample,
)
from pioneer_push_predictor.features.types import SurfaceFeatures

__all__ = [
    "FeatureParams",
    "FeaturesError",
    "Plane",
    "Segmentation",
    "Subsampling",
    "SurfaceFeatures",
    "curvature_from_descriptor",
    "estimate_normals",
    "estimate_object_pose",
    "extract_features",
    "farthest_point_indices",
    "feature_frames",
    "fit_ground_plane",
    "principal_curvatures",
    "segment_object",
    "voxel_downsample",
]
