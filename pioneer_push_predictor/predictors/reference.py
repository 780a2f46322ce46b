"""Reference predictors that use what only the simulator knows: the paper's baseline and
the physics oracle."""

from __future__ import annotations

import time
from typing import cast

import numpy as np

from pioneer_push_predictor.geometry import relative
from pioneer_push_predictor.learning import BaselinePredictor, PushPrediction
from pioneer_push_predictor.predictors.base import (
    Family,
    GroundTruth,
    Needs,
    PredictorSpec,
    PushQuery,
    register,
)
from pioneer_push_predictor.predictors.errors import PredictorError
from pioneer_push_predictor.sim import World, parse_object

#: Friction of the oracle's simulation: the mean of the training range.
ORACLE_FRICTION = 0.25


def _require_truth(name: str, truth: GroundTruth | None) -> GroundTruth:
    if truth is None:
        msg = f"the {name} predictor needs the object's true pose (a simulation only)"
        raise PredictorError(msg)
    return truth


class Baseline:
    """The paper's baseline (§V-C): the true start pose translated along the command."""

    def predict(
        self, query: PushQuery, rng: np.random.Generator, truth: GroundTruth | None = None
    ) -> PushPrediction:
        del rng  # deterministic
        truth = _require_truth("baseline", truth)
        return BaselinePredictor().predict(
            query.action,
            link=query.link,
            link_pose=query.link_pose,
            true_object_pose=truth.object_start,
        )


class Oracle:
    """MuJoCo with the object's true shape and :data:`ORACLE_FRICTION`, from the push's
    true start state: one prediction, of the true object frame. Worlds are kept per object
    file for the life of the predictor."""

    def __init__(self, friction: float = ORACLE_FRICTION) -> None:
        self.friction = float(friction)
        self._worlds: dict[tuple[str, str, tuple[float, float]], World] = {}

    def _world(self, truth: GroundTruth) -> World:
        # cast: tuple() turns a given list into a tuple; it stays the (low, high) pair.
        friction = cast("tuple[float, float]", tuple(truth.friction_range))
        key = (truth.object_text, truth.object_name, friction)
        if key not in self._worlds:
            if not truth.object_text:
                msg = "the oracle needs the object file's text"
                raise PredictorError(msg)
            spec = parse_object(truth.object_text, name=truth.object_name)
            self._worlds[key] = World(spec, friction)
        return self._worlds[key]

    def predict(
        self, query: PushQuery, rng: np.random.Generator, truth: GroundTruth | None = None
    ) -> PushPrediction:
        del rng  # deterministic
        t0 = time.perf_counter()
        truth = _require_truth("oracle", truth)
        assert query.robot_pose is not None  # set in PushQuery.__post_init__
        a = query.action
        result = self._world(truth).push(
            query.robot_pose,
            truth.object_start,
            (a.linear_x, a.angular_z),
            a.duration,
            friction=self.friction,
        )
        final = result.object_poses[-1:]
        start = np.asarray(truth.object_start, dtype=np.float64).reshape(7)
        return PushPrediction(
            final.copy(),
            np.zeros(1),
            relative(start, final),
            query.link,
            query.link_pose,
            query.robot_pose,
            start.copy(),
            np.full(7, np.nan),
            np.zeros((0, 7)),
            a,
            time.perf_counter() - t0,
        )


BASELINE = register(
    PredictorSpec(
        "baseline",
        "Baseline",
        Family.REFERENCE,
        lambda resources: Baseline(),
        frozenset({Needs.TRUTH}),
        "the paper's baseline: the true start pose moved along the command (no rotation)",
        rank=0,
    )
)
ORACLE = register(
    PredictorSpec(
        "oracle",
        "Oracle",
        Family.REFERENCE,
        lambda resources: Oracle(),
        frozenset({Needs.TRUTH}),
        "MuJoCo with the true shape, mass and the mean friction: the physics limit",
        rank=50,
    )
)

__all__ = ["BASELINE", "ORACLE", "ORACLE_FRICTION", "Baseline", "Oracle"]
