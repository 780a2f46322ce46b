"""Surface features from a single depth shot (paper §III-A); pure core."""

from pioneer_push_predictor.features.types import SurfaceFeatures

__all__ = ["SurfaceFeatures"]
