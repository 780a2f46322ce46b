"""The ``noise_floor`` reference: the same push re-simulated with other hidden physics.

It knows everything a simulator knows — the true shape, the true start pose — except the
one draw of hidden physics (friction, and in the perturbed world mass, centre of mass,
torsion, softness) the world made for the push: it draws :data:`NOISE_FLOOR_DRAWS` others
from the same distribution and predicts their outcomes. Its error is the part of any
predictor's error that no knowledge of the object can remove; its density (kernels on
the draws, as :mod:`~pioneer_push_predictor.predictors.physics`) is what a perfect model
of the world's randomness would say.
"""

from __future__ import annotations

import time
from typing import cast

import numpy as np

from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.learning import PushPrediction
from pioneer_push_predictor.predictors.base import (
    Family,
    GroundTruth,
    Needs,
    PredictorSpec,
    PushQuery,
    register,
)
from pioneer_push_predictor.predictors.errors import PredictorError
from pioneer_push_predictor.predictors.physics import (
    kernel_density,
    planar_poses,
    prediction_from_planar,
)
from pioneer_push_predictor.sim import World, parse_object
from pioneer_push_predictor.sim.errors import SimError, SimulationError

#: Re-simulations per push.
NOISE_FLOOR_DRAWS = 8
#: Kernel floor (m, m, rad): the re-simulations are exact, so only a token bandwidth.
NOISE_FLOOR_KERNEL = (0.001, 0.001, float(np.deg2rad(0.2)))


class NoiseFloor:
    """See the module docstring. Worlds are kept per object file and world kind."""

    def __init__(self, draws: int = NOISE_FLOOR_DRAWS) -> None:
        self.draws = int(draws)
        self._worlds: dict[tuple, World] = {}

    def _world(self, truth: GroundTruth) -> World:
        # cast: tuple() turns a given list into a tuple; it stays the (low, high) pair.
        friction = cast("tuple[float, float]", tuple(truth.friction_range))
        key = (truth.object_text, truth.object_name, friction, truth.world)
        if key not in self._worlds:
            if not truth.object_text:
                msg = "the noise floor needs the object file's text"
                raise PredictorError(msg)
            spec = parse_object(truth.object_text, name=truth.object_name)
            self._worlds[key] = World(spec, friction, world=truth.world)
        return self._worlds[key]

    def predict(
        self, query: PushQuery, rng: np.random.Generator, truth: GroundTruth | None = None
    ) -> PushPrediction:
        t0 = time.perf_counter()
        if truth is None:
            msg = "the noise_floor predictor needs the object's truth (a simulation only)"
            raise PredictorError(msg)
        world = self._world(truth)
        a = query.action
        start = np.asarray(truth.object_start, dtype=np.float64).reshape(7)
        kept: list[FloatArray] = []
        assert query.robot_pose is not None  # set in PushQuery.__post_init__
        for _ in range(self.draws):
            try:
                result = world.push(
                    query.robot_pose, start, (a.linear_x, a.angular_z), a.duration,
                    hidden=world.sample_hidden(rng),
                )  # fmt: skip
            except (SimError, SimulationError):
                continue
            kept.append(result.object_poses[-1])
        if not kept:
            msg = "every re-simulation of the push failed"
            raise PredictorError(msg)
        finals = np.asarray(kept)
        density = kernel_density(planar_poses(finals, start), NOISE_FLOOR_KERNEL)
        return prediction_from_planar(
            query, start, finals, density, None, t0, {"draws": str(len(finals))}
        )


NOISE_FLOOR = register(
    PredictorSpec(
        "noise_floor",
        "Noise floor",
        Family.REFERENCE,
        lambda resources: NoiseFloor(),
        frozenset({Needs.TRUTH}),
        "the true shape and start, re-simulated with other draws of the hidden physics",
        rank=51,
    )
)

__all__ = ["NOISE_FLOOR", "NOISE_FLOOR_DRAWS", "NoiseFloor"]
