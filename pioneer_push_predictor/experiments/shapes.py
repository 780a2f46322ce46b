"""Pushes on shapes that are neither training nor test objects, for calibration.

The paper's validation set is the training cube at two other poses: it says how well the
models interpolate, not how wrong they are on a new shape. The density calibration of the
improved predictors is therefore fitted on those pushes *and* on pushes of the validation
shapes in ``pioneer_push_predictor/data/validation_objects/`` (a box, a pentagonal prism,
a rounded square, a cylinder — none of them a test object or an example), made like the
test protocol: one shot per shape at :data:`SHAPE_POSE` (or several, the object turned
between them: more views, and in the perturbed world more camera mounts), contacts from the
query density of the model's contact models, every action of the link's action set once.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pioneer_push_predictor import robot
from pioneer_push_predictor.experiments.errors import ExperimentError
from pioneer_push_predictor.experiments.pushes import (
    PushRecord,
    feasible_contacts,
    simulate_pushes,
)
from pioneer_push_predictor.experiments.runner import RunOptions
from pioneer_push_predictor.experiments.shot import Shot, object_pose_on_ground, take_shot
from pioneer_push_predictor.learning import ACTION_RANGES, Action, PushModel
from pioneer_push_predictor.sim import World, load_object

#: Where the validation shapes' files are.
VALIDATION_OBJECTS_DIR = Path(__file__).resolve().parent.parent / "data" / "validation_objects"
#: Pose ``(x, y, yaw)`` and camera heading of the validation shapes' shots (none of the
#: training, validation or test poses).
SHAPE_POSE = (1.3, -0.25, -0.4)
SHAPE_HEADING = -0.2


def validation_objects() -> tuple[Path, ...]:
    """The validation shapes' object files, sorted by name."""
    return tuple(sorted(VALIDATION_OBJECTS_DIR.glob("*.yaml")))


@dataclass(frozen=True)
class ShapePushes:
    """One validation shape's shot and pushes."""

    name: str
    shot: Shot
    pushes: tuple[PushRecord, ...]


def shape_pushes(
    model: PushModel,
    objects: Sequence[str | Path] | None = None,
    contacts_per_link: int = 6,
    seed: int = 0,
    options: RunOptions | None = None,
    world: str = "nominal",
    shots: int = 1,
    actions_per_contact: int = 0,
) -> list[ShapePushes]:
    """``contacts_per_link`` feasible contacts per link on each shape, every action once,
    in the ``world`` (``nominal`` or ``perturbed``: its shots and hidden physics); with
    ``shots`` > 1, that many shots per shape, the object turned by ``2π / shots`` between
    them (one :class:`ShapePushes` per shot; the first is the single shot's); with
    ``actions_per_contact`` > 0, each contact is pushed with that many actions drawn from
    its link's range (:data:`~pioneer_push_predictor.learning.ACTION_RANGES`) instead."""
    out = []
    for i, obj in enumerate(objects if objects is not None else validation_objects()):
        spec = load_object(str(obj))
        sim = World(spec, world=world)
        gen = np.random.default_rng([seed, 11, i])
        x, y, yaw = SHAPE_POSE
        for k in range(shots):
            turned = yaw + 2.0 * np.pi * k / shots
            shot = take_shot(sim, object_pose_on_ground(sim, x, y, turned), SHAPE_HEADING, gen)
            contacts: dict[robot.Link, np.ndarray] = {}
            for link, cm in model.contact_models.items():
                if link not in (robot.Link.FRONT, robot.Link.SIDE):
                    continue
                try:
                    contacts[link] = feasible_contacts(
                        sim, shot, cm, contacts_per_link, model.settings.query, options, gen
                    )
                except ExperimentError:
                    continue  # a link that cannot push this shape: its pushes are left out
            if contacts:
                drawn: dict[robot.Link, Sequence[Sequence[Action]]] | None = None
                if actions_per_contact > 0:
                    drawn = {link: [ACTION_RANGES[link].sample(actions_per_contact, gen)
                                    for _ in c] for link, c in contacts.items()}  # fmt: skip
                pushes = simulate_pushes(sim, 0, shot, contacts, 1, options, gen,
                                         contact_actions=drawn)  # fmt: skip
                out.append(ShapePushes(spec.name, shot, tuple(pushes)))
    return out
