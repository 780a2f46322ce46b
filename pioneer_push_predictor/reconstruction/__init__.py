"""Collision shapes from one depth shot (pure core, no ROS): an upright prism whose
footprint is completed for the side the camera did not see. See
:mod:`pioneer_push_predictor.reconstruction.shape`."""

from pioneer_push_predictor.reconstruction.errors import ReconstructionError
from pioneer_push_predictor.reconstruction.shape import (
    Completion,
    Reconstruction,
    ReconstructionSettings,
    reconstruct,
)

__all__ = [
    "Completion",
    "Reconstruction",
    "ReconstructionError",
    "ReconstructionSettings",
    "reconstruct",
]
