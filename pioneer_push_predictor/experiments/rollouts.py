"""One push rollout as a job: what to simulate, and what comes back.

Every experiment — a dataset for ``pioneer-push collect``, the training and validation
sets, the test pushes of the evaluation — is a batch of :class:`RolloutJob` s run by
:func:`simulate` on a :func:`~pioneer_push_predictor.experiments.runner.run_jobs`
backend. A job names its object by the YAML text of its object file (so any worker can
build the world) and carries its own seed; a worker keeps one compiled
:class:`~pioneer_push_predictor.sim.World` per object.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pioneer_push_predictor.experiments.runner import worker_cache
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.sim import World, parse_object
from pioneer_push_predictor.sim.hidden import HiddenParams


@dataclass(frozen=True)
class RolloutJob:
    """Push the object of ``object_text`` (its object file, named ``object_name``) from
    ``robot_pose`` / ``object_pose`` (``(7,)`` world) with ``twist`` ``(vx, wz)`` held for
    ``duration`` s. ``friction``: the contact friction, or None to sample it from
    ``friction_range`` with the job's ``seed``; trajectories are kept every
    ``sample_every`` control steps; ``link`` (``front``/``side``), when given, is the link
    whose touch is reported."""

    object_text: str
    object_name: str
    friction_range: tuple[float, float]
    robot_pose: FloatArray
    object_pose: FloatArray
    twist: tuple[float, float]
    duration: float
    seed: int
    friction: float | None = None
    sample_every: int = 10
    link: str | None = None
    #: The push's hidden physics (overrides ``friction``; None: nominal with ``friction``).
    hidden: HiddenParams | None = None


@dataclass(frozen=True)
class Rollout:
    """What a :class:`RolloutJob` gave: the friction in force, the final poses, and
    trajectories sampled every ``sample_every`` control steps (``times`` ``(K,)`` s,
    poses ``(K, 7)``, ``ground_contact`` ``(K,)`` contact points); ``touched`` ``(G,)``:
    robot geom ``g`` (``robot_geoms[g]``) touched the object at some time;
    ``link_touched``: the job's link did (False without a link)."""

    friction: float
    object_end: FloatArray
    robot_end: FloatArray
    times: FloatArray
    object_trajectory: FloatArray
    robot_trajectory: FloatArray
    ground_contact: np.ndarray
    touched: np.ndarray
    robot_geoms: tuple[str, ...]
    link_touched: bool
    hidden: HiddenParams | None = None


def rollout_world(object_text: str, object_name: str, friction_range) -> World:
    """The :class:`World` of an object file's text, compiled once per worker."""
    key = ("world", object_text, object_name, tuple(friction_range))
    return worker_cache(
        key, lambda: World(parse_object(object_text, name=object_name), tuple(friction_range))
    )


def simulate(job: RolloutJob) -> Rollout:
    """Run one :class:`RolloutJob` (a module-level function, for worker processes)."""
    world = rollout_world(job.object_text, job.object_name, job.friction_range)
    result = world.push(
        job.robot_pose,
        job.object_pose,
        job.twist,
        job.duration,
        friction=job.friction,
        rng=np.random.default_rng(job.seed),
        hidden=job.hidden,
    )
    idx = np.arange(0, len(result.times), job.sample_every)
    touched: np.ndarray = np.asarray(result.robot_contacts.any(axis=0))
    link_touched = False
    if job.link is not None:
        geom = result.robot_geom_names.index(f"link_{job.link}")
        link_touched = bool(result.robot_contacts[:, geom].any())
    return Rollout(
        friction=result.friction,
        object_end=result.object_poses[-1],
        robot_end=result.robot_poses[-1],
        times=result.times[idx],
        object_trajectory=result.object_poses[idx],
        robot_trajectory=result.robot_poses[idx],
        ground_contact=result.ground_contacts[idx],
        touched=touched,
        robot_geoms=result.robot_geom_names,
        link_touched=link_touched,
        hidden=result.hidden,
    )
