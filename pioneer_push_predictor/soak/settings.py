"""What a soak run does and what it must reach (pure, no ROS).

:class:`SoakSettings` is one run of ``pioneer-push soak``: how long, how many clients, how
busy the machine is made, the pushes executed, the seed, where the results go; its
:meth:`SoakSettings.targets` are the pass marks, the full counts scaled down for runs
shorter than :data:`FULL_DURATION_S` unless given.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from pioneer_push_predictor.soak.errors import SoakError
from pioneer_push_predictor.soak.report import SoakTargets

#: Actions the clients ask for: (name, linear.x m/s, angular.z rad/s).
ACTIONS = (("straight", 0.1, 0.0), ("left", 0.1, math.radians(10.0)),
           ("right", 0.1, -math.radians(10.0)))  # fmt: skip
#: How far ahead of the robot's viewing pose the scenario places its object (m).
OBJECT_DISTANCE = 1.2
#: Longest wait for one answer, for the chain to come up, for a fresh shot (s).
CALL_TIMEOUT_S = 30.0
STARTUP_TIMEOUT_S = 120.0
SHOT_TIMEOUT_S = 15.0
#: Scenario cycles (reset, shot, prediction, push) before the memory is first measured: the
#: first shots and pushes allocate buffers that stay (DDS histories, shared memory, caches).
WARM_UP_CYCLES = 3
#: Seconds between two memory samples during the run.
RSS_SAMPLE_S = 15.0
#: Seconds the soak's full targets are written for (shorter runs scale the counts).
FULL_DURATION_S = 600.0
#: Seconds of the pushes asked for (the shipped model's are 4 s pushes); the executed push
#: may be shorter (``push_duration``): the soak checks that pushes run, not how well they
#: were predicted (the demo and the evaluation do that).
PREDICT_DURATION_S = 4.0
#: Objects the scenario loop uses (small enough to see whole from the viewing pose).
SCENARIO_OBJECTS = ("test_cube", "cuboid", "triangular_prism", "rounded_triangular_prism",
                    "cylinder", "training_cube")  # fmt: skip
#: Seconds from the start of one call of a client to the start of its next (a call that
#: takes longer delays the next one: never more than one call of a client is open). The
#: soak offers a set load — 4 clients, 0.57 calls/s, at most 344 calls in 600 s — rather
#: than as many calls as the predictor can answer: clients that called again as soon as
#: they had an answer kept the one prediction queue full, and the scenario loop's own
#: prediction waited behind them (docs/reliability.md).
CLIENT_PERIOD_S = 7.0


@dataclass(frozen=True)
class SoakSettings:
    """One soak run. ``duration`` (s of load), ``clients`` (``predict_push`` callers, each
    starting a call every ``client_period`` s), ``hog_workers`` (busy loops),
    ``push_duration`` (s each executed push holds its twist), ``model`` (None: the shipped
    model), ``seed`` (objects, poses, requests), ``out`` (folder for the results),
    ``warm_up`` (scenario cycles before memory is first measured), ``min_calls``,
    ``min_resets``, ``min_pushes`` (None: the full targets scaled by ``duration``)."""

    duration: float = FULL_DURATION_S
    clients: int = 4
    hog_workers: int = os.cpu_count() or 2
    push_duration: float = 2.0
    model: Path | None = None
    seed: int = 0
    out: Path = Path("soak_out")
    warm_up: int = WARM_UP_CYCLES
    client_period: float = CLIENT_PERIOD_S
    min_calls: int | None = None
    min_resets: int | None = None
    min_pushes: int | None = None

    def __post_init__(self) -> None:
        least = (self.min_calls, self.min_resets, self.min_pushes)
        positive = (self.duration, self.push_duration, self.client_period)
        if not (all(math.isfinite(v) and v > 0 for v in positive) and self.clients >= 1
                and self.hog_workers >= 0 and self.warm_up >= 0
                and all(n is None or n >= 0 for n in least)):  # fmt: skip
            msg = (
                "duration, clients, push duration, client period must be > 0; "
                "hog workers, warm-up, min calls, min resets, min pushes >= 0"
            )
            raise SoakError(msg)

    def targets(self) -> SoakTargets:
        """The pass marks: the counts given, else the full ones scaled by ``duration``."""
        scale = min(1.0, self.duration / FULL_DURATION_S)
        full = SoakTargets()
        scaled = (full.min_predict_calls, full.min_resets, full.min_pushes)
        given = (self.min_calls, self.min_resets, self.min_pushes)
        calls, resets, pushes = (
            math.ceil(v * scale) if n is None else n for n, v in zip(given, scaled, strict=True)
        )
        return SoakTargets(min_predict_calls=calls, min_resets=resets, min_pushes=pushes)
