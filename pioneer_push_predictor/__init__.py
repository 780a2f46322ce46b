"""pioneer_push_predictor: feature-based push prediction for a Pioneer 3-DX with a bumper.

The core (everything but :mod:`pioneer_push_predictor.ros`) imports no rclpy and no
message packages; the ROS nodes are thin adapters over it.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("pioneer_push_predictor")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0+unknown"

__all__ = ["__version__"]
