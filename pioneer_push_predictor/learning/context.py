"""The context of a contact: where the object's centre and the pushing link are, seen from
the contact frame.

The paper's motion models condition on the contact alone — the link's pose ``u`` relative to
the contact frame and the curvature ``r``. On a flat face that does not say *where along
the face* the link pushes: every feature of the face is an equally good contact frame, so
a push through the centre and a push near a corner look alike to the expert, although the
first slides the object straight and the second turns it. The improved models add a
context vector to each kernel's condition:

- robot–object experts: the object's centre in the contact frame, ``(y, z)`` (contact
  frames have x up, z the outward normal: y is the offset along the surface, z the depth
  of the centre behind it);
- object–environment experts: the object's centre in their frame, ``(y, z)``, and the
  pushing link's position in it, ``(y, z)`` — where the push comes from, seen from the
  ground contact.

The centre is :func:`~pioneer_push_predictor.features.centre.estimate_object_centre` of the
features (top-face centroid when the top face is seen), so training and prediction compute
it the same way from a shot.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.features.centre import estimate_object_centre
from pioneer_push_predictor.geometry import inverse, transform_points
from pioneer_push_predictor.geometry.se3 import FloatArray, as_float

#: Contact-frame axes kept in a context (y along the surface, z the normal).
KEPT_AXES = (1, 2)
#: Context sizes of robot–object and object–environment kernels.
ROBOT_CONTEXT = 2
ENVIRONMENT_CONTEXT = 4


def object_centre(features: SurfaceFeatures) -> FloatArray:
    """``(3,)`` the object's centre estimated from the features (world)."""
    return estimate_object_centre(features.positions)


def _in_frames(frames: FloatArray, point: FloatArray) -> FloatArray:
    """``(N, 2)`` the kept axes of ``point`` ``(3,)`` in each of ``frames`` ``(N, 7)``."""
    local = transform_points(inverse(frames), np.broadcast_to(point, (len(frames), 3)))
    return local[:, KEPT_AXES]


def robot_context(frame: ArrayLike, centre: ArrayLike) -> FloatArray:
    """``(2,)`` the object's centre in the robot–object contact frame ``(7,)``."""
    f = as_float(frame, 7, "contact frame").reshape(1, 7)
    out: FloatArray = _in_frames(f, np.asarray(centre, dtype=np.float64).reshape(3))[0]
    return out


def environment_context(frames: ArrayLike, centre: ArrayLike, link_pose: ArrayLike) -> FloatArray:
    """``(k, 4)`` per object–environment frame ``(k, 7)``: the centre's and the link's
    positions in it."""
    f = as_float(frames, 7, "environment frames").reshape(-1, 7)
    c = np.asarray(centre, dtype=np.float64).reshape(3)
    s = as_float(link_pose, 7, "link pose").reshape(7)[:3]
    if len(f) == 0:
        return np.zeros((0, ENVIRONMENT_CONTEXT))
    return np.concatenate([_in_frames(f, c), _in_frames(f, s)], axis=1)
