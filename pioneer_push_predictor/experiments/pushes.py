"""Pushes from query-density contacts, simulated in parallel (training, validation, test).

The paper's protocol (§V-A, §V-B): for each robot–object contact model, a query density on
the object's single shot; contacts drawn from it, infeasible ones discarded (the robot
starts in collision, or its push never touches the object); each action of the link's
action set applied ``repeats`` times with friction sampled per rollout.

Feasibility is decided in the main process, in the order the candidates were drawn, by a
probe push (straight, mean friction) per candidate; rollouts run as jobs
(:func:`~pioneer_push_predictor.experiments.runner.run_jobs`), each with its own seed
drawn up front (its friction too), so the result does not depend on how they are run.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from pioneer_push_predictor import robot
from pioneer_push_predictor.experiments.errors import ExperimentError
from pioneer_push_predictor.experiments.rollouts import Rollout, RolloutJob, simulate
from pioneer_push_predictor.experiments.runner import RunOptions, run_jobs
from pioneer_push_predictor.experiments.shot import Shot
from pioneer_push_predictor.learning import (
    STRAIGHT,
    TURN_LEFT,
    TURN_RIGHT,
    Action,
    ContactModel,
    LinkContactModel,
    QuerySettings,
    build_query_density,
)
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.rng import RngLike, as_generator
from pioneer_push_predictor.sim import World
from pioneer_push_predictor.sim.errors import SimError
from pioneer_push_predictor.sim.hidden import HiddenParams
from pioneer_push_predictor.sim.world import CONTROL_DT, PENETRATION_TOL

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
#: Trajectory samples kept per push (s), in control steps.
SAMPLE_DT = 0.1
SAMPLE_EVERY = round(SAMPLE_DT / CONTROL_DT)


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
    #: The push's hidden physics (the perturbed world draws more than the friction).
    hidden: HiddenParams | None = None


def _rollouts(jobs: Sequence[RolloutJob], options: RunOptions, desc: str) -> list[Rollout]:
    try:
        return run_jobs(simulate, jobs, options, desc, "push")
    except SimError as err:
        msg = f"a rollout failed: {err}"
        raise ExperimentError(msg) from err


def feasible_contacts(
    world: World,
    shot: Shot,
    contact_model: ContactModel,
    n: int,
    query_settings: QuerySettings | None = None,
    options: RunOptions | None = None,
    rng: RngLike = None,
) -> np.ndarray:
    """``(n, 7)`` feasible link poses (world) from the query density of ``contact_model``
    on the shot's features, in the order drawn.

    Feasible: the robot placed there does not penetrate the object by more than
    ``PENETRATION_TOL``, and a straight push at the mean friction makes the link touch the
    object. Raises :class:`ExperimentError` when fewer than ``n`` of the
    ``CANDIDATE_FACTOR · n`` candidates are feasible.
    """
    options = options or RunOptions()
    gen = as_generator(rng)
    if not isinstance(contact_model, LinkContactModel):
        msg = "feasible contacts need a robot–object contact model, not the environment's"
        raise ExperimentError(msg)
    link = contact_model.link
    try:
        density = build_query_density(contact_model, shot.features, query_settings, gen)
    except LearningError as err:
        msg = f"no query density for the {link.value} link on {world.spec.name!r}: {err}"
        raise ExperimentError(_with_reach_note(msg, world)) from err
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
        RolloutJob(
            text,
            world.spec.name,
            world.friction_range,
            base_poses[i],
            shot.object_pose,
            (STRAIGHT.linear_x, STRAIGHT.angular_z),
            STRAIGHT.duration,
            0,
            friction=mean_mu,
            sample_every=SAMPLE_EVERY,
            link=link.value,
        )
        for i in placeable
    ]
    probes = _rollouts(jobs, options, f"probe {link.value}")
    keep = [i for i, p in zip(placeable, probes, strict=True) if p.link_touched][:n]
    if len(keep) < n:
        msg = (
            f"only {len(keep)} of {len(link_poses)} {link.value}-link contacts drawn from the "
            f"query density on {world.spec.name!r} are feasible (need {n})"
        )
        raise ExperimentError(_with_reach_note(msg, world))
    return link_poses[keep]


def _with_reach_note(msg: str, world: World) -> str:
    """``msg``, followed by why no link reaches the object when it is below the bumper."""
    note = robot.bumper_reach_note(world.spec.height)
    return f"{msg}; {note}" if note else msg


def simulate_pushes(
    world: World,
    shot_index: int,
    shot: Shot,
    contacts: dict[robot.Link, np.ndarray],
    repeats: int,
    options: RunOptions | None = None,
    rng: RngLike = None,
    actions: Mapping[robot.Link, Sequence[Action]] | None = None,
    contact_actions: dict[robot.Link, Sequence[Sequence[Action]]] | None = None,
) -> list[PushRecord]:
    """Every action of each link's action set, ``repeats`` times, from every contact;
    ``contact_actions[link][c]``, when given for a link, are contact ``c``'s own actions
    (e.g. drawn from an action range) instead of the link's set.

    Each rollout draws its hidden physics (:meth:`World.sample_hidden`: the friction from
    the world's range, and more in the perturbed world) from its own seed.
    """
    options = options or RunOptions()
    gen = as_generator(rng)
    action_sets: dict[robot.Link, Sequence[Action]] = dict(actions or ACTION_SETS)
    per_contact = dict(contact_actions or {})
    for link, lists in per_contact.items():
        if len(lists) != len(contacts.get(link, ())):
            msg = (
                f"{len(lists)} action lists for the {link.value} link's "
                f"{len(contacts.get(link, ()))} contacts"
            )
            raise ExperimentError(msg)
    text = world.spec.text or ""
    if not text:
        msg = f"object {world.spec.name!r} has no YAML text (needed by worker processes)"
        raise ExperimentError(msg)
    meta, jobs = [], []
    for link, poses in contacts.items():
        for c, link_pose in enumerate(poses):
            base = robot.base_pose_from_link(link_pose, link)
            base[2] = 0.0
            mine = per_contact[link][c] if link in per_contact else action_sets[link]
            for action in mine:
                for k in range(repeats):
                    seed = int(gen.integers(2**63 - 1))
                    hidden = world.sample_hidden(np.random.default_rng([seed, 1]))
                    mu = hidden.ground_friction
                    meta.append((link, c, action, k, seed, link_pose, base))
                    jobs.append(
                        RolloutJob(
                            text,
                            world.spec.name,
                            world.friction_range,
                            base,
                            shot.object_pose,
                            (action.linear_x, action.angular_z),
                            action.duration,
                            seed,
                            friction=mu,
                            sample_every=SAMPLE_EVERY,
                            link=link.value,
                            hidden=hidden,
                        )
                    )
    results = _rollouts(jobs, options, f"pushes {world.spec.name}")
    return [
        PushRecord(
            shot=shot_index,
            link=link,
            contact=c,
            action=action,
            repeat=k,
            seed=seed,
            friction=r.friction,
            link_pose=link_pose,
            robot_start=base,
            object_start=shot.object_pose,
            object_end=r.object_end,
            robot_end=r.robot_end,
            link_touched=r.link_touched,
            object_trajectory=r.object_trajectory,
            robot_trajectory=r.robot_trajectory,
            ground_contact=r.ground_contact,
            touched=r.touched,
            robot_geoms=r.robot_geoms,
            hidden=r.hidden,
        )
        for (link, c, action, k, seed, link_pose, base), r in zip(meta, results, strict=True)
    ]
