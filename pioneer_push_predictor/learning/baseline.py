"""The paper's baseline predictor (§V-C), exactly as written, with the same output record.

It knows the object's true centre of mass and encodes planar sliding: the object keeps its
orientation and height and its COM is translated by ``b``. For the linear push ``b`` is the
command's linear velocity ``a_i`` times the duration ``l``, turned from the robot's base frame
into the world. For angular pushes ``b`` comes from the vector ``ã_i`` in the base frame's
xy-plane at an angle ``α`` to ``a_i``, ``α`` being the command's angular velocity about z —
taken literally, as the paper writes it: the number of rad/s used as an angle in rad
(±10°/s → ±10°), with ``|ã_i| = |a_i|``.
"""

from __future__ import annotations

import time

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.geometry import make_pose, pose_to_se2, quat_conjugate, quat_rotate
from pioneer_push_predictor.geometry.se3 import FloatArray, as_float
from pioneer_push_predictor.learning.motion import Action, ActionLike
from pioneer_push_predictor.learning.predictor import PushPrediction
from pioneer_push_predictor.robot import Link, base_pose_from_link, parse_link


def baseline_translation(action: Action, base_pose: ArrayLike) -> FloatArray:
    """``(3,)`` world translation ``b`` of the baseline for ``action`` from ``base_pose``."""
    action = Action(*map(float, action))
    yaw = pose_to_se2(as_float(base_pose, 7, "base pose"))[2]
    alpha = action.angular_z  # the paper's α: the angular velocity's value, as an angle
    length = action.linear_x * action.duration
    heading = yaw + alpha
    return np.array([length * np.cos(heading), length * np.sin(heading), 0.0])


class BaselinePredictor:
    """§V-C baseline: one prediction, log-likelihood 0, needs the true object pose."""

    def predict(
        self,
        action: ActionLike,
        *,
        link: Link | str,
        link_pose: ArrayLike,
        true_object_pose: ArrayLike,
    ) -> PushPrediction:
        t0 = time.perf_counter()
        action = Action(*map(float, action))
        link = parse_link(link)
        link_pose = as_float(link_pose, 7, "link pose").reshape(7)
        start = as_float(true_object_pose, 7, "object pose").reshape(7).copy()
        base = base_pose_from_link(link_pose, link)
        final = start.copy()
        final[:3] += baseline_translation(action, base)
        # Object-frame motion m_b = b⁻¹ ∘ b': a pure translation (orientation unchanged).
        motion = make_pose(quat_rotate(quat_conjugate(start[3:]), final[:3] - start[:3]))
        return PushPrediction(
            final[None],
            np.zeros(1),
            motion[None],
            link,
            link_pose,
            base,
            start,
            np.full(7, np.nan),
            np.zeros((0, 7)),
            action,
            time.perf_counter() - t0,
        )
