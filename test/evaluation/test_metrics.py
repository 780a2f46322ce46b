"""The paper's error measures and the frame bookkeeping of the evaluation."""

from __future__ import annotations

import numpy as np
import pytest

from pioneer_push_predictor.evaluation import (
    NORMALISATION_LENGTH,
    pose_errors,
    predicted_true_poses,
)
from pioneer_push_predictor.geometry import compose, make_pose, quat_from_yaw
from pioneer_push_predictor.learning import STRAIGHT, PushPrediction
from pioneer_push_predictor.robot import Link


def test_d_ang_and_d_norm_follow_the_paper():
    true = make_pose([1.0, 0.0, 0.1], quat_from_yaw(0.3))
    same = pose_errors(true, true)
    assert same.d_norm[0] == pytest.approx(0.0, abs=1e-12)
    flipped = true.copy()
    flipped[3:] *= -1.0  # the same rotation
    assert pose_errors(true, flipped).d_ang[0] == pytest.approx(0.0, abs=1e-12)
    half_turn = make_pose(true[:3], quat_from_yaw(0.3 + np.pi))
    assert pose_errors(true, half_turn).d_ang[0] == pytest.approx(1.0)
    moved = make_pose([1.1, 0.0, 0.1], quat_from_yaw(0.3 + 0.5))
    err = pose_errors(true, moved)
    assert err.d_lin[0] == pytest.approx(0.1)
    assert err.d_ang[0] == pytest.approx(np.sin(0.25) ** 2)
    assert err.d_norm[0] == pytest.approx(err.d_ang[0] / 2 + 0.1 / (2 * NORMALISATION_LENGTH))


def test_a_perfect_motion_in_the_estimated_frame_scores_zero():
    true_start = make_pose([1.0, 0.2, 0.1], quat_from_yaw(0.4))
    estimate = make_pose([0.95, 0.18, 0.09], quat_from_yaw(1.2))  # centroid, PCA axes
    world_motion = make_pose([0.3, 0.1, 0.0], quat_from_yaw(0.5))
    true_end = compose(world_motion, true_start)
    predicted = compose(world_motion, estimate)[None]
    prediction = PushPrediction(
        predicted,
        np.zeros(1),
        np.zeros((1, 7)),
        Link.FRONT,
        np.zeros(7),
        np.zeros(7),
        estimate,
        np.zeros(7),
        np.zeros((0, 7)),
        STRAIGHT,
        0.0,
    )
    finals = predicted_true_poses(prediction, true_start)
    assert pose_errors(true_end, finals).d_norm[0] == pytest.approx(0.0, abs=1e-9)
