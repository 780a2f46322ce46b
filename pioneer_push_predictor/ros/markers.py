"""``/predicted_poses``: a prediction drawn for RViz and Foxglove (``visualization_msgs``).

The object is drawn as the box that holds its features, attached to the object frame:
grey at the initial pose (with the features as points), and at each predicted final pose
coloured from green (best) to red, more opaque the likelier it is (relative likelihood
``exp(L_i − L_best)``). The contact link is a blue plate, the robot's body a translucent
box at the base pose it starts from. Every array begins with DELETEALL, so a new
prediction replaces the last one.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.geometry import compose, inverse, make_pose, transform_points
from pioneer_push_predictor.learning import PushPrediction
from pioneer_push_predictor.robot import BODY_CLEARANCE, BODY_FRONT, BODY_REAR, BODY_SIZE, LINKS
from pioneer_push_predictor.ros.conversions import pose_to_msg

#: Boxes are never thinner than this (m), so a single visible face still shows.
MIN_BOX_EXTENT = 0.01
FEATURE_POINT_SIZE = 0.008
#: Alpha of the least and the most likely prediction.
ALPHA_RANGE = (0.08, 0.6)
NAMESPACES = ("object", "features", "predictions", "link", "robot")


def object_box(features: SurfaceFeatures) -> tuple[np.ndarray, np.ndarray]:
    """``(centre_in_object (7,), size (3,))``: the box in the object frame holding the
    feature positions (the object frame is ``features.object_pose``)."""
    local = transform_points(inverse(features.object_pose), features.positions)
    lo, hi = local.min(axis=0), local.max(axis=0)
    size = np.maximum(hi - lo, MIN_BOX_EXTENT)
    return make_pose(0.5 * (lo + hi)), size


def _color(r: float, g: float, b: float, a: float) -> ColorRGBA:
    return ColorRGBA(r=float(r), g=float(g), b=float(b), a=float(a))


def _box(ns: str, ident: int, pose: np.ndarray, size: np.ndarray, color: ColorRGBA) -> Marker:
    m = Marker(ns=ns, id=ident, type=Marker.CUBE, action=Marker.ADD)
    m.pose = pose_to_msg(pose)
    m.scale.x, m.scale.y, m.scale.z = (float(v) for v in size)
    m.color = color
    m.lifetime = Duration()  # forever (until the next DELETEALL)
    return m


def prediction_markers(
    prediction: PushPrediction, features: SurfaceFeatures, frame_id: str, stamp: Time
) -> MarkerArray:
    """The markers of one prediction, in ``frame_id`` (the odom frame), stamped ``stamp``."""
    markers = [Marker(action=Marker.DELETEALL)]
    centre, size = object_box(features)
    start = compose(prediction.initial_object_pose, centre)
    markers.append(_box("object", 0, start, size, _color(0.6, 0.6, 0.6, 0.5)))
    points = Marker(ns="features", id=0, type=Marker.POINTS, action=Marker.ADD)
    points.pose.orientation.w = 1.0
    points.scale.x = points.scale.y = FEATURE_POINT_SIZE
    points.color = _color(0.2, 0.2, 0.2, 1.0)
    points.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in features.positions]
    markers.append(points)
    ll = np.asarray(prediction.log_likelihoods, dtype=np.float64)
    weight = np.exp(ll - ll.max()) if len(ll) else ll
    ranks = np.linspace(0.0, 1.0, len(ll)) if len(ll) > 1 else np.zeros(len(ll))
    lo, hi = ALPHA_RANGE
    # Draw the worst first so the best is on top.
    for i in reversed(range(len(ll))):
        pose = compose(prediction.object_poses[i], centre)
        color = _color(ranks[i], 1.0 - 0.6 * ranks[i], 0.1, lo + (hi - lo) * weight[i])
        markers.append(_box("predictions", i, pose, size, color))
    geometry = LINKS[prediction.link]
    plate = compose(prediction.link_pose, make_pose([-0.5 * geometry.size[0], 0.0, 0.0]))
    markers.append(_box("link", 0, plate, geometry.size, _color(0.1, 0.3, 1.0, 0.9)))
    body = compose(
        prediction.robot_pose,
        make_pose([0.5 * (BODY_FRONT - BODY_REAR), 0.0, BODY_CLEARANCE + 0.5 * BODY_SIZE[2]]),
    )
    markers.append(_box("robot", 0, body, BODY_SIZE, _color(0.2, 0.2, 0.8, 0.25)))
    for m in markers:
        m.header.frame_id = frame_id
        m.header.stamp = stamp
    return MarkerArray(markers=markers)
