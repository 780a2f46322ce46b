"""Synthetic shots shared by the query-density tests."""

from __future__ import annotations

import numpy as np

from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
from pioneer_push_predictor.learning.synthetic import SYNTHETIC_CAMERA, box_shot

#: Extents (m) of the cuboid the query tests shoot.
CUBOID = np.array([0.2, 0.3, 0.3])


def cuboid_shot(seed: int = 3):
    """``(features, pose)``: the cuboid standing at (1.1, 0.2) turned by −0.3 rad, shot by
    the synthetic camera with noise ``seed``."""
    pose = make_pose([1.1, 0.2, 0.15], quat_from_yaw(-0.3))
    return box_shot(CUBOID, pose, SYNTHETIC_CAMERA, rng=seed), pose
