"""Pushes from query-density contacts, simulated in parallel (training, validation, test).

The paper's protocol (§V-A, §V-B): for each robot–object contact model, a query density on
the object's single shot; contacts drawn from it, infeasible ones discarded (the robot
starts in collision, or its push never touches the object); each action of the link's
action set applied ``repeats`` times with friction sampled per rollout.

Feasibility is decided in the main process, in the order the candidates were drawn, by a
probe push (straight, mean friction) per candidate; rollouts run in ``workers`` processes,
each with its own seed drawn up front (its friction too), so the result does not depend on
``workers``.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from pioneer_push_predictor import robot
from pioneer_push_predictor.learning import (
    STRAIGHT,
    TURN_LEFT,
    TURN_RIGHT,
    Action,
    ContactModel,
    QuerySettings,
    build_query_density,
)
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.rng import RngLike, as_generator
from pioneer_push_predictor.sim import World, parse_object
from pioneer_push_predictor.sim.errors import SimError
from pioneer_push_predictor.sim.world import PENETRATION_TOL
from pioneer_push_predictor.training.errors import TrainingError
from pioneer_push_predictor.training.shot import Shot

#: The paper's action sets (§V-A). The side link is the left one (``Link.SIDE``, at the
#: front-left corner): turning left (+10°/s) keeps its face on the object, turning right
#: swings it away (measured in the MuJoCo world: the right turn loses contact within
#: about a second), so the side set is straight and +10°/s.
ACTION_SETS: dict[robot.Link, tuple[Action, ...]] = {
    robot.Link.FRONT: (STRAIGHT, TURN_LEFT, TURN_RIGHT),
    robot.Link.SIDE: (STRAIGHT, TURN_LEFT),
}
#: Candidates drawn from the query density per contact wanted (before feasibility).
CANDIDATE_FACTOR = 4
#: Trajectory samples kept per push (s).
SAMPLE_DT = 0.1


@dataclass(frozen=True)
class PushRecord:
    """One simulated push, poses ``(7,)`` world. ``shot``: index of the shot it starts
    from; ``contact``: index of the contact (per shot and link); ``link_touched``: the
    pushing link touched the object; ``object_trajectory`` ``(K, 7)`` every
    :data:`SAMPLE_DT`."""

    shot: int
    link: robot.Link
    contact: int
    action: Action
    repeat: int
    seed: int
    friction: float
    link_pose: np.ndarray
    robot_start: np.ndarray
    object_start: np.ndarray
    object_end: np.ndarray
    robot_end: np.ndarray
    link_touched: bool
    object_trajectory: np.ndarray
    robot_trajectory: np.ndarray
    ground_contact: np.ndarray
    touched: np.ndarray
    robot_geoms: tuple[str, ...]


_WORLDS: dict[tuple[str, str, tuple[float, float]], World] = {}


def cached_world(yaml_text: str, name: str, friction_range: tuple[float, float]) -> World:
    """A :class:`World` per object text (one per process; rollouts reset it)."""
    key = (yaml_text, name, tuple(friction_range))
    if key not in _WORLDS:
        _WORLDS[key] = World(parse_object(yaml_text, name=name), friction_range)
    return _WORLDS[key]


def _simulate(job: tuple) -> dict:
    text, name, friction_range, robot_pose, object_pose, action, friction, seed, link = job
    world = cached_world(text, name, friction_range)
    rng = np.random.default_rng(seed)
    result = world.push(
        robot_pose,
        object_pose,
        (action.linear_x, action.angular_z),
        action.duration,
        friction=friction,
        rng=rng,
    )
    every = max(1, round(SAMPLE_DT / (result.times[1] - result.times[0])))
    geom = result.robot_geom_names.index(f"link_{link}")
    return {
        "friction": result.friction,
        "object_end": result.object_poses[-1],
        "robot_end": result.robot_poses[-1],
        "link_touched": bool(result.robot_contacts[:, geom].any()),
        "object_trajectory": result.object_poses[::every],
        "robot_trajectory": result.robot_poses[::every],
        "ground_contact": result.ground_contacts[::every],
        "touched": result.robot_contacts.any(axis=0),
        "robot_geoms": result.robot_geom_names,
    }


def run_jobs(jobs: Sequence[tuple], workers: int, desc: str, progress: bool) -> list[dict]:
    """Simulate ``jobs`` (in order) in ``workers`` processes, with a progress bar."""
    from tqdm import tqdm

    if workers < 1:
        msg = f"--workers must be at least 1, got {workers}"
        raise TrainingError(msg)
    bar = tqdm(total=len(jobs), desc=desc, unit="push", disable=not progress, leave=False)
    out: list[dict] = []
    try:
        if workers == 1 or len(jobs) < 2:
            for job in jobs:
                out.append(_simulate(job))
                bar.update()
        else:
            chunk = max(1, len(jobs) // (8 * workers))
            with ProcessPoolExecutor(max_workers=workers) as pool:
                for result in pool.map(_simulate, jobs, chunksize=chunk):
                    out.append(result)
                    bar.update()
    except SimError as err:
        msg = f"a rollout failed: {err}"
        raise TrainingError(msg) from err
    finally:
        bar.close()
    return out


def feasible_contacts(
    world: World,
    shot: Shot,
    contact_model: ContactModel,
    n: int,
    query_settings: QuerySettings | None = None,
    workers: int = 1,
    progress: bool = False,
    rng: RngLike = None,
) -> np.ndarray:
    """``(n, 7)`` feasible link poses (world) from the query density of ``contact_model``
    on the shot's features, in the order drawn.

    Feasible: the robot placed there does not penetrate the object by more than
    ``PENETRATION_TOL``, and a straight push at the mean friction makes the link touch the
    object. Raises :class:`TrainingError` when fewer than ``n`` of the
    ``CANDIDATE_FACTOR · n`` candidates are feasible.
    """
    gen = as_generator(rng)
    link = contact_model.link
    try:
        density = build_query_density(contact_model, shot.features, query_settings, gen)
    except LearningError as err:
        msg = f"no query density for the {link.value} link on {world.spec.name!r}: {err}"
        raise TrainingError(msg) from err
    candidates = density.sample(CANDIDATE_FACTOR * n, gen)
    # sample() orders by Q^L; restore a random order so the kept ones are a fair draw.
    order = gen.permutation(len(candidates))
    link_poses = candidates.link_poses[order]
    base_poses = candidates.base_poses[order]
    base_poses[:, 2] = 0.0
    placeable = []
    for i, base in enumerate(base_poses):
        world.place(base, shot.object_pose, world.friction)
        if world.contacts()[2] <= PENETRATION_TOL:
            placeable.append(i)
    mean_mu = float(np.mean(world.friction_range))
    text = world.spec.text or ""
    jobs = [
        (
            text,
            world.spec.name,
            world.friction_range,
            base_poses[i],
            shot.object_pose,
            STRAIGHT,
            mean_mu,
            0,
            link.value,
        )
        for i in placeable
    ]
    probes = run_jobs(jobs, workers, f"probe {link.value}", progress)
    keep = [i for i, p in zip(placeable, probes, strict=True) if p["link_touched"]][:n]
    if len(keep) < n:
        msg = (
            f"only {len(keep)} of {len(link_poses)} {link.value}-link contacts drawn from the "
            f"query density on {world.spec.name!r} are feasible (need {n})"
        )
        raise TrainingError(msg)
    return link_poses[keep]


def simulate_pushes(
    world: World,
    shot_index: int,
    shot: Shot,
    contacts: dict[robot.Link, np.ndarray],
    repeats: int,
    workers: int = 1,
    progress: bool = False,
    rng: RngLike = None,
    actions: dict[robot.Link, Sequence[Action]] | None = None,
) -> list[PushRecord]:
    """Every action of each link's action set, ``repeats`` times, from every contact.

    Friction is sampled per rollout from the world's range (its own seed per push).
    """
    gen = as_generator(rng)
    actions = actions or ACTION_SETS
    text = world.spec.text or ""
    if not text:
        msg = f"object {world.spec.name!r} has no YAML text (needed by worker processes)"
        raise TrainingError(msg)
    meta, jobs = [], []
    for link, poses in contacts.items():
        for c, link_pose in enumerate(poses):
            base = robot.base_pose_from_link(link_pose, link)
            base[2] = 0.0
            for action in actions[link]:
                for k in range(repeats):
                    seed = int(gen.integers(2**63 - 1))
                    mu = world.sample_friction(np.random.default_rng([seed, 1]))
                    meta.append((link, c, action, k, seed, link_pose, base))
                    jobs.append(
                        (
                            text,
                            world.spec.name,
                            world.friction_range,
                            base,
                            shot.object_pose,
                            action,
                            mu,
                            seed,
                            link.value,
                        )
                    )
    results = run_jobs(jobs, workers, f"pushes {world.spec.name}", progress)
    return [
        PushRecord(
            shot_index,
            link,
            c,
            action,
            k,
            seed,
            r["friction"],
            link_pose,
            base,
            shot.object_pose,
            r["object_end"],
            r["robot_end"],
            r["link_touched"],
            r["object_trajectory"],
            r["robot_trajectory"],
            r["ground_contact"],
            r["touched"],
            r["robot_geoms"],
        )
        for (link, c, action, k, seed, link_pose, base), r in zip(meta, results, strict=True)
    ]
