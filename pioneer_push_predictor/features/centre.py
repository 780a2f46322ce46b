"""Where the object's centre is, from one shot — less dependent on the viewpoint than the
centroid of the visible points.

The centroid of the points a camera sees lies between the object's centre and the camera
(only the near half of the surface is visible): on the 0.2 m cube seen from 1.2 m it sits
2–4 cm towards the camera, and it moves as the camera moves. For an object resting on the
ground the camera usually sees its whole top face, and for the upright prisms and
cylinders pushed here the top face's centre is the footprint's centre. So:

1. **Top face**: the points within :data:`TOP_BAND` of the highest one (and, when normals
   are given, whose normals are within :data:`TOP_NORMAL_DEG` of vertical — the learned
   predictors give none: near the camera-side edge the normals tilt towards the side
   face, and leaving those points out pulls the centre ≈ 8 mm away from the camera). If
   there are at least :data:`TOP_MIN_POINTS` and their region covers at least
   :data:`TOP_MIN_SHARE` of the region of all points, the centre is the area centroid of
   the top points' region.
2. **Otherwise** (top hidden or partial: a tall object, a low camera): the area centroid of
   the region of all points projected to the ground — still biased towards the camera, by
   less than the point centroid.

A region is the set of :data:`CELL` grid cells the points fall in, closed by
:data:`CLOSING` cells (gaps between sparse points filled) with its holes filled: an area
centroid, so the uneven point density of an oblique view does not pull it, and right for
non-convex shapes (an L or a T) where a convex hull's centroid is not.

The height is half the highest point (the object stands on the ground). Used by the
improved learned predictors (:mod:`pioneer_push_predictor.learning.context`); the
paper's §V-B pose (:func:`~pioneer_push_predictor.features.estimation.estimate_object_pose`)
is unchanged.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.features.errors import FeaturesError
from pioneer_push_predictor.geometry.se3 import FloatArray

#: Height band (m) below the highest point that counts as the top face.
TOP_BAND = 0.015
#: A top-face normal is within this angle (degrees) of vertical.
TOP_NORMAL_DEG = 25.0
#: Fewest top-face points to trust the top face.
TOP_MIN_POINTS = 8
#: The top face's region must cover at least this share of the whole region's area.
TOP_MIN_SHARE = 0.3
#: Grid cell (m) and closing (cells) of a region.
CELL = 0.01
CLOSING = 2


def _region_centroid(xy: FloatArray) -> tuple[FloatArray, float]:
    """Area centroid ``(2,)`` and area (m²) of the region covered by ``(N, 2)`` points."""
    from scipy import ndimage

    lo = xy.min(axis=0) - (CLOSING + 1) * CELL
    idx = np.floor((xy - lo) / CELL).astype(int)
    shape = idx.max(axis=0) + CLOSING + 2
    grid = np.zeros(tuple(shape), dtype=bool)
    grid[idx[:, 0], idx[:, 1]] = True
    structure = np.ones((3, 3), dtype=bool)
    grid = ndimage.binary_closing(grid, structure=structure, iterations=CLOSING)
    grid = ndimage.binary_fill_holes(grid)
    cells = np.argwhere(grid)
    if len(cells) == 0:
        return xy.mean(axis=0), 0.0
    return lo + (cells.mean(axis=0) + 0.5) * CELL, float(len(cells)) * CELL * CELL


def estimate_object_centre(
    positions: ArrayLike, normals: ArrayLike | None = None, ground_z: float = 0.0
) -> FloatArray:
    """``(3,)`` the object's centre (see the module docstring) from surface points
    ``(N, 3)`` and, if known, their outward normals ``(N, 3)`` (world, z up)."""
    pts = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    if len(pts) < 3 or not np.isfinite(pts).all():
        msg = f"the object's centre needs >= 3 finite points, got {len(pts)}"
        raise FeaturesError(msg)
    top_z = float(pts[:, 2].max())
    top = pts[:, 2] >= top_z - TOP_BAND
    if normals is not None:
        n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
        top &= n[:, 2] >= np.cos(np.deg2rad(TOP_NORMAL_DEG))
    all_centre, all_area = _region_centroid(pts[:, :2])
    centre = all_centre
    if top.sum() >= TOP_MIN_POINTS:
        top_centre, top_area = _region_centroid(pts[top, :2])
        if all_area > 0.0 and top_area >= TOP_MIN_SHARE * all_area:
            centre = top_centre
    return np.array([centre[0], centre[1], ground_z + 0.5 * (top_z - ground_z)])
