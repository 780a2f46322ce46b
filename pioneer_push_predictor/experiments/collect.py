"""Batches of push rollouts from face-middle contacts, as datasets (``pioneer-push collect``).

The result is a :class:`~pioneer_push_predictor.experiments.dataset.PushDataset` without
shots (its contacts are face middles, not drawn from a query density)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pioneer_push_predictor import robot
from pioneer_push_predictor.experiments.dataset import PushDataset
from pioneer_push_predictor.experiments.errors import CollectError
from pioneer_push_predictor.experiments.rollouts import RolloutJob, rollout_world, simulate
from pioneer_push_predictor.experiments.runner import RunOptions, run_jobs
from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
from pioneer_push_predictor.sim import (
    ObjectSpec,
    contact_faces,
    load_object,
    robot_pose_for_contact,
)
from pioneer_push_predictor.sim.errors import SimError
from pioneer_push_predictor.sim.hidden import DEFAULT_FRICTION_RANGE, WorldKind, resolve_world
from pioneer_push_predictor.sim.world import CONTROL_DT, PENETRATION_TOL

#: Placements that fail (robot in collision) are redrawn at most this many times each.
MAX_PLACEMENT_TRIES = 20


@dataclass(frozen=True)
class CollectPlan:
    """What :func:`collect` simulates: ``contacts`` placements of ``link`` flat against a
    face middle of ``obj`` (a library name, a file or a spec), each pushed ``rollouts``
    times per action: ``speed`` (m/s) with each of ``yaw_rates_deg`` (deg/s) for
    ``duration`` s, friction uniform in ``friction_range``, trajectories sampled every
    ``sample_dt`` s, in the ``world`` (``nominal`` or ``perturbed``: each push's hidden
    physics — mass, centre of mass, ground and bumper friction, torsion, softness — drawn
    from the perturbed world's ranges)."""

    obj: ObjectSpec | str
    link: str = "front"
    contacts: int = 10
    rollouts: int = 4
    speed: float = 0.1
    yaw_rates_deg: Sequence[float] = (0.0,)
    duration: float = 4.0
    friction_range: tuple[float, float] = DEFAULT_FRICTION_RANGE
    sample_dt: float = 0.1
    world: str = "nominal"


def collect(plan: CollectPlan, seed: int = 0, options: RunOptions | None = None) -> PushDataset:
    """Run the pushes of ``plan`` (every rollout with its own seed drawn from ``seed``, so
    the result does not depend on ``options.workers`` or the backend) and return them as
    a dataset (no shots)."""
    obj, link, contacts, rollouts = plan.obj, plan.link, plan.contacts, plan.rollouts
    speed, yaw_rates_deg, duration = plan.speed, plan.yaw_rates_deg, plan.duration
    friction_range, sample_dt, world = plan.friction_range, plan.sample_dt, plan.world
    spec = obj if isinstance(obj, ObjectSpec) else load_object(obj)
    physics = resolve_world(world)
    link_enum = robot.parse_link(link)
    if contacts < 1 or rollouts < 1:
        msg = f"contacts and rollouts must be at least 1, got {contacts} and {rollouts}"
        raise CollectError(msg)
    every = round(sample_dt / CONTROL_DT)
    if every < 1 or abs(every * CONTROL_DT - sample_dt) > 1e-9:
        msg = f"the sample interval must be a multiple of {CONTROL_DT} s, got {sample_dt}"
        raise CollectError(msg)
    text = spec.text or ""
    if not text:
        msg = "the object spec has no YAML text to store in the dataset"
        raise CollectError(msg)
    sim = rollout_world(text, spec.name, friction_range)
    faces = contact_faces(sim.spec)
    rng = np.random.default_rng(seed)
    placements = []
    for _ in range(contacts):
        for _try in range(MAX_PLACEMENT_TRIES):
            face = faces[rng.integers(len(faces))]
            yaw = rng.uniform(-np.pi, np.pi)
            object_pose = make_pose([0.0, 0.0, sim.spec.rest_height], quat_from_yaw(yaw))
            robot_pose = robot_pose_for_contact(object_pose, face, link_enum)
            sim.place(robot_pose, object_pose, sim.friction)
            if sim.contacts()[2] <= PENETRATION_TOL:
                placements.append((face.index, robot_pose, object_pose))
                break
        else:
            msg = f"no collision-free placement of link {link_enum.value} on {spec.name!r}"
            raise CollectError(msg)
    jobs: list[RolloutJob] = []
    meta = []
    seeds = rng.integers(0, 2**63 - 1, size=contacts * len(yaw_rates_deg) * rollouts)
    for c, (face_index, robot_pose, object_pose) in enumerate(placements):
        for rate in yaw_rates_deg:
            twist = (speed, np.deg2rad(rate))
            for _ in range(rollouts):
                s = int(seeds[len(jobs)])
                hidden = None
                if physics.kind is WorldKind.PERTURBED:
                    hidden = physics.ranges.sample(spec.height, np.random.default_rng([s, 1]))
                jobs.append(
                    RolloutJob(
                        text,
                        spec.name,
                        (friction_range[0], friction_range[1]),
                        robot_pose,
                        object_pose,
                        twist,
                        duration,
                        s,
                        sample_every=every,
                        hidden=hidden,
                    )
                )
                meta.append((c, face_index, twist, s, robot_pose, object_pose))
    try:
        results = run_jobs(simulate, jobs, options, "pushes", "push")
    except SimError as err:
        msg = f"a rollout failed: {err}"
        raise CollectError(msg) from err
    first = results[0]
    return PushDataset(
        object_name=spec.name,
        object_yaml=text,
        link=np.array([link_enum.value] * len(jobs)),
        contact_index=np.array([m[0] for m in meta]),
        face_index=np.array([m[1] for m in meta]),
        twist=np.array([m[2] for m in meta], dtype=np.float64),
        duration=np.full(len(jobs), round(duration / CONTROL_DT) * CONTROL_DT),
        friction=np.array([r.friction for r in results]),
        seed=np.array([m[3] for m in meta], dtype=np.int64),
        robot_start=np.array([m[4] for m in meta]),
        object_start=np.array([r.object_trajectory[0] for r in results]),
        object_end=np.array([r.object_end for r in results]),
        robot_end=np.array([r.robot_end for r in results]),
        times=first.times,
        object_trajectory=np.array([r.object_trajectory for r in results]),
        robot_trajectory=np.array([r.robot_trajectory for r in results]),
        link_touched=np.array(
            [r.touched[first.robot_geoms.index(f"link_{link_enum.value}")] for r in results]
        ),
        touched=np.array([r.touched for r in results]),
        robot_geoms=np.array(first.robot_geoms),
        ground_contact=np.array([r.ground_contact for r in results]),
    )
