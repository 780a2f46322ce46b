"""The currency of the method: surface features of one object (paper §III-A)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pioneer_push_predictor.geometry.se3 import FloatArray


@dataclass(frozen=True)
class SurfaceFeatures:
    """Features of one object seen in one depth shot, all in one frame (usually ``odom``).

    ``poses``: ``(N, 7)`` feature frames ``[x, y, z, qx, qy, qz, qw]``: z = outward surface
    normal (towards the camera), x = principal curvature direction, y = z × x.
    ``curvatures``: ``(N, 2)`` descriptor ``r = (r1, r2)``, ``r1 ≥ r2 ≥ 0``; its scale is
    documented by the estimator that made it.
    ``object_pose``: ``(7,)`` the object's estimated pose (paper §V-B: centroid of the
    object points, axes from the eigenvectors of their covariance).
    ``points``: ``(M, 3)`` the segmented object points the features came from.
    ``stamp``: seconds of the source cloud (0 when unknown).
    """

    poses: FloatArray
    curvatures: FloatArray
    object_pose: FloatArray
    points: FloatArray
    stamp: float = 0.0

    def __post_init__(self) -> None:
        n = len(self.poses)
        if self.poses.shape != (n, 7) or self.curvatures.shape != (n, 2):
            msg = (
                f"features need poses (N, 7) and curvatures (N, 2), got {self.poses.shape} "
                f"and {self.curvatures.shape}"
            )
            raise ValueError(msg)
        if self.object_pose.shape != (7,):
            msg = f"object_pose must have shape (7,), got {self.object_pose.shape}"
            raise ValueError(msg)

    def __len__(self) -> int:
        return len(self.poses)

    @property
    def positions(self) -> FloatArray:
        return self.poses[:, :3]

    def subset(self, index: np.ndarray) -> SurfaceFeatures:
        return SurfaceFeatures(
            self.poses[index], self.curvatures[index], self.object_pose, self.points, self.stamp
        )
