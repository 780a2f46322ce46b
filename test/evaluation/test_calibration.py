"""Calibration: is the true final pose inside the predicted spread?"""

from __future__ import annotations

import numpy as np
import pytest

from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
from pioneer_push_predictor.metrics import (
    COVER_DISTANCE,
    coverage,
    hull_distance,
)


def _pose(x, y, yaw=0.0):
    return make_pose([x, y, 0.1], quat_from_yaw(yaw))


def test_hull_distance_inside_outside_and_degenerate():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]])
    assert hull_distance([0.5, 0.2], square) == 0.0
    assert hull_distance([2.0, 0.5], square) == pytest.approx(1.0)
    assert hull_distance([-1.0, -1.0], square) == pytest.approx(np.sqrt(2.0))
    # one point, two points, collinear points
    assert hull_distance([3.0, 4.0], [[0.0, 0.0]]) == pytest.approx(5.0)
    assert hull_distance([0.5, 1.0], [[0.0, 0.0], [1.0, 0.0]]) == pytest.approx(1.0)
    line = [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0]]
    assert hull_distance([0.5, 0.0], line) == pytest.approx(0.0)


def test_coverage_inside_and_outside_the_spread():
    start = _pose(0.0, 0.0)
    corners = ((0.30, -0.02, -0.1), (0.30, 0.02, 0.1), (0.32, 0.0, 0.0))
    preds = np.array([_pose(x, y, yaw) for x, y, yaw in corners])
    inside = coverage(_pose(0.31, 0.0, 0.05), preds, start)
    assert inside.both and inside.hull_distance == 0.0 and inside.yaw_gap == 0.0
    assert inside.spread > 0.0
    far = coverage(_pose(0.31 + 2 * COVER_DISTANCE + 0.3, 0.0, 0.05), preds, start)
    assert not far.position and far.yaw and not far.both
    turned = coverage(_pose(0.31, 0.0, 0.5), preds, start)
    assert turned.position and not turned.yaw
    # a single prediction: within the tolerance of it
    one = coverage(_pose(0.30 + 0.5 * COVER_DISTANCE, 0.0), _pose(0.30, 0.0)[None], start)
    assert one.position and one.spread == 0.0
