"""The paper's training and validation sets on the training cube (§V-A), as datasets.

:func:`make_push_set` takes one camera shot of the cube per pose in the plan, learns the
robot–object contact models from the first shot with each link in full contact with the
face the camera sees best, draws feasible contacts from their query densities on every
shot (:func:`~pioneer_push_predictor.experiments.pushes.feasible_contacts`) and pushes from
each with every action of the link's action set, ``repeats`` times with sampled friction.

- :data:`TRAINING_PLAN`: one shot, 100 contacts per link, 5 repeats → 1,500 front + 1,000
  side pushes (the paper's 2,500).
- :data:`EXTRA_TRAINING_PLAN`: the flat set's extra training object, a long box (its
  centre farther behind a pushed face than the cube's ever is), 500 pushes.
- :data:`VALIDATION_PLAN`: two other cube poses seen from other headings, 25 contacts per
  link and shot, 4 repeats → 1,000 pushes (the paper's validation set size).
- :data:`ACTION_TRAINING_PLAN`, :data:`ACTION_VALIDATION_PLAN`: the same shots and
  contacts, but each contact pushed once with each of ``actions_per_contact`` actions of its
  own, drawn from the link's :class:`~pioneer_push_predictor.learning.ActionRange`
  (:data:`~pioneer_push_predictor.learning.ACTION_RANGES`: 0.05–0.30 m/s, 1–6 s, the front
  link −20…+20°/s, the side link 0…+20°/s; the paper's five actions lie inside): 20 per
  contact → 2,000 front + 2,000 side pushes; 8 per contact → 800 validation pushes. They
  train the action-conditioned motion models (:mod:`~pioneer_push_predictor.learning.actions`).

The result is a :class:`~pioneer_push_predictor.experiments.dataset.PushDataset` with its
shots (:class:`~pioneer_push_predictor.experiments.dataset.ShotData`), which make it
self-contained for training: the shots' features and the full-contact link poses the
contact models are learned from. :func:`load_push_set` reads one back for training as a
:class:`PushSet`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from functools import cached_property
from pathlib import Path

import numpy as np

from pioneer_push_predictor import robot
from pioneer_push_predictor.experiments.dataset import ContactSource, PushDataset, ShotData
from pioneer_push_predictor.experiments.errors import ExperimentError
from pioneer_push_predictor.experiments.pushes import (
    ACTION_SETS,
    PushRecord,
    feasible_contacts,
    simulate_pushes,
)
from pioneer_push_predictor.experiments.runner import RunOptions
from pioneer_push_predictor.experiments.shot import (
    Shot,
    full_contact_link_pose,
    object_pose_on_ground,
    take_shot,
)
from pioneer_push_predictor.features import SurfaceFeatures
from pioneer_push_predictor.learning import (
    ACTION_RANGES,
    Action,
    ActionRange,
    ContactSettings,
    LinkContactModel,
    QuerySettings,
    TrainingPush,
    learn_robot_contact_model,
)
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.rng import as_generator
from pioneer_push_predictor.sim import DEFAULT_FRICTION_RANGE, ObjectSpec, World, load_object
from pioneer_push_predictor.sim.world import CONTROL_DT


@dataclass(frozen=True)
class ShotPlan:
    """Where the cube stands for one shot: ``(x, y)`` m, ``yaw`` rad, camera ``heading``."""

    x: float
    y: float
    yaw: float
    heading: float


@dataclass(frozen=True)
class PushSetPlan:
    """A training or validation set: shots, contacts per link and shot, repeats."""

    obj: str = "training_cube"
    shots: tuple[ShotPlan, ...] = (ShotPlan(1.2, 0.0, 0.35, 0.0),)
    contacts_per_link: int = 100
    repeats: int = 5
    links: tuple[str, ...] = ("front", "side")
    friction_range: tuple[float, float] = DEFAULT_FRICTION_RANGE
    contact: ContactSettings = field(default_factory=ContactSettings)
    query: QuerySettings = field(default_factory=QuerySettings)
    #: Hidden physics of the pushes and shots: ``nominal`` or ``perturbed``.
    world: str = "nominal"
    #: Actions drawn per contact from the link's range, each pushed ``repeats`` times
    #: (0: every action of the link's action set, the paper's).
    actions_per_contact: int = 0
    #: The range each link's actions are drawn from, by link name (missing links:
    #: :data:`~pioneer_push_predictor.learning.ACTION_RANGES`).
    action_ranges: dict[str, ActionRange] = field(default_factory=dict)
    #: The object whose contact models (its first shot's, link in full contact) draw the
    #: contacts; None: ``obj``'s own. The dataset's contact models stay ``obj``'s.
    query_object: str | None = None

    def action_range(self, link: robot.Link) -> ActionRange:
        """The range ``link``'s actions are drawn from."""
        return self.action_ranges.get(link.value, ACTION_RANGES[link])

    def with_action_bounds(
        self,
        speed: tuple[float, float] | None = None,
        turn_rate: tuple[float, float] | None = None,
        duration: tuple[float, float] | None = None,
    ) -> PushSetPlan:
        """This plan with every link's action range (from
        :data:`~pioneer_push_predictor.learning.ACTION_RANGES`) bounded by the given
        intervals instead (m/s, rad/s, s; None: the link's own). The side link keeps only
        the left turns of ``turn_rate``, its mirror image the right ones.

        Raises:
            LearningError: an interval is not finite with low <= high (or not positive).
        """
        ranges = {}
        for name in self.links:
            link = robot.parse_link(name)
            r = ACTION_RANGES[link]
            if speed is not None:
                r = replace(r, speed=speed)
            if duration is not None:
                r = replace(r, duration=duration)
            if turn_rate is not None:
                lo, hi = turn_rate
                if link is robot.Link.SIDE:
                    lo = max(lo, 0.0)
                elif link is robot.Link.SIDE_RIGHT:
                    hi = min(hi, 0.0)
                r = replace(r, turn_rate=(lo, hi))
            ranges[link.value] = r
        return replace(self, action_ranges=ranges)


TRAINING_PLAN = PushSetPlan()
#: The same plan on the training cylinder (r 0.09 m): the curved model set's training set.
#: Its contacts are drawn by the training cube's contact models, which draw the query
#: poses the curved set is asked about (the shipped model's query density): the
#: cylinder's own, learned from one centred full contact, keep the link within ±1 cm of
#: the cylinder's centre line, where the queries reach ±9 cm.
CURVED_TRAINING_PLAN = PushSetPlan(obj="training_cylinder", query_object="training_cube")
#: The flat set's extra training object (the improved predictors only): the long box,
#: 50 contacts per link drawn by the training cube's contact models, 2 repeats → 300
#: front + 200 side pushes.
EXTRA_TRAINING_PLAN = PushSetPlan(
    obj="training_long_box", query_object="training_cube", contacts_per_link=50, repeats=2
)
VALIDATION_PLAN = PushSetPlan(
    shots=(ShotPlan(0.9, 0.6, -0.6, 0.5), ShotPlan(1.5, -0.4, 1.1, -0.25)),
    contacts_per_link=25,
    repeats=4,
)
#: The training set over the action range: 100 contacts per link, 20 drawn actions each.
ACTION_TRAINING_PLAN = PushSetPlan(contacts_per_link=100, repeats=1, actions_per_contact=20)
#: The extra object over the action range: 50 contacts per link, 20 drawn actions each.
EXTRA_ACTION_TRAINING_PLAN = replace(
    EXTRA_TRAINING_PLAN, repeats=1, actions_per_contact=ACTION_TRAINING_PLAN.actions_per_contact
)
#: The validation set over the action range: the validation shots, 8 drawn actions each.
ACTION_VALIDATION_PLAN = PushSetPlan(
    shots=VALIDATION_PLAN.shots, contacts_per_link=25, repeats=1, actions_per_contact=8
)


def make_push_set(
    plan: PushSetPlan = TRAINING_PLAN, seed: int = 0, options: RunOptions | None = None
) -> PushDataset:
    """Generate the pushes of ``plan`` and return them as a dataset with its shots."""
    spec = load_object(plan.obj)
    world = World(spec, (plan.friction_range[0], plan.friction_range[1]), world=plan.world)
    root = np.random.SeedSequence(seed)
    shot_seeds = root.spawn(len(plan.shots))
    links = [robot.parse_link(lk) for lk in plan.links]
    if plan.actions_per_contact < 0:
        msg = f"actions per contact must be >= 0, got {plan.actions_per_contact}"
        raise ExperimentError(msg)
    for link in links:
        if link not in ACTION_SETS and not plan.actions_per_contact:
            msg = f"no action set for the {link.value} link; use one of front, side"
            raise ExperimentError(msg)
    shots: list[Shot] = []
    records: list[PushRecord] = []
    contact_poses: dict[robot.Link, np.ndarray] = {}
    models = {}
    if plan.query_object is not None:
        query_world = World(load_object(plan.query_object), plan.friction_range, world=plan.world)
        first = plan.shots[0]
        at = object_pose_on_ground(query_world, first.x, first.y, first.yaw)
        query_gen = as_generator(np.random.default_rng(root.spawn(1)[0]))
        query_shot = take_shot(query_world, at, first.heading, query_gen)
        models = _contact_models(query_world, query_shot, links, plan.contact)
    for s, (sp, ss) in enumerate(zip(plan.shots, shot_seeds, strict=True)):
        gen = as_generator(np.random.default_rng(ss))
        shot = take_shot(world, object_pose_on_ground(world, sp.x, sp.y, sp.yaw), sp.heading, gen)
        shots.append(shot)
        if s == 0:
            for link in links:
                contact_poses[link] = full_contact_link_pose(world, shot, link)
            if plan.query_object is None:
                models = _contact_models(world, shot, links, plan.contact, contact_poses)
        contacts = {
            link: feasible_contacts(
                world,
                shot,
                models[link],
                plan.contacts_per_link,
                plan.query,
                options,
                gen,
            )
            for link in links
        }
        contact_actions: dict[robot.Link, Sequence[Sequence[Action]]] | None = None
        if plan.actions_per_contact:
            contact_actions = {
                link: [
                    plan.action_range(link).sample(plan.actions_per_contact, gen)
                    for _ in range(len(contacts[link]))
                ]
                for link in links
            }
        records += simulate_pushes(
            world, s, shot, contacts, plan.repeats, options, gen, contact_actions=contact_actions
        )
    return _dataset(spec, shots, records, contact_poses)


def _contact_models(
    world: World,
    shot: Shot,
    links: Sequence[robot.Link],
    settings: ContactSettings,
    link_poses: dict[robot.Link, np.ndarray] | None = None,
) -> dict[robot.Link, LinkContactModel]:
    """Each link's contact model learned on ``shot`` with the link in full contact (at
    ``link_poses``, else where :func:`full_contact_link_pose` puts it)."""
    models = {}
    for link in links:
        pose = (link_poses or {}).get(link)
        if pose is None:
            pose = full_contact_link_pose(world, shot, link)
        try:
            models[link] = learn_robot_contact_model(shot.features, pose, link, settings)
        except LearningError as err:
            msg = f"cannot learn the {link.value} contact model on {world.spec.name!r}: {err}"
            raise ExperimentError(msg) from err
    return models


def _dataset(
    spec: ObjectSpec,
    shots: Sequence[Shot],
    records: Sequence[PushRecord],
    contact_poses: dict[robot.Link, np.ndarray],
) -> PushDataset:
    """The dataset (pushes and shots) of simulated pushes."""
    n = len(records)
    k = min(len(r.object_trajectory) for r in records)
    contact_ids: dict[tuple, int] = {}
    for r in records:
        contact_ids.setdefault((r.shot, r.link, r.contact), len(contact_ids))
    fe = [s.features for s in shots]
    return PushDataset(
        object_name=spec.name,
        object_yaml=spec.text or "",
        link=np.array([r.link.value for r in records]),
        contact_index=np.array([contact_ids[(r.shot, r.link, r.contact)] for r in records]),
        face_index=np.full(n, -1),
        twist=np.array([[r.action.linear_x, r.action.angular_z] for r in records]),
        duration=np.array([round(r.action.duration / CONTROL_DT) * CONTROL_DT for r in records]),
        friction=np.array([r.friction for r in records]),
        seed=np.array([r.seed for r in records], dtype=np.int64),
        robot_start=np.array([r.robot_start for r in records]),
        object_start=np.array([r.object_start for r in records]),
        object_end=np.array([r.object_end for r in records]),
        robot_end=np.array([r.robot_end for r in records]),
        times=np.arange(k) * 0.1,
        object_trajectory=np.array([r.object_trajectory[:k] for r in records]),
        robot_trajectory=np.array([r.robot_trajectory[:k] for r in records]),
        link_touched=np.array([r.link_touched for r in records]),
        touched=np.array([r.touched for r in records]),
        robot_geoms=np.array(records[0].robot_geoms),
        ground_contact=np.array([r.ground_contact[:k] for r in records]),
        shots=ShotData(
            link_pose=np.array([r.link_pose for r in records]),
            action_repeat=np.array([r.repeat for r in records]),
            shot_index=np.array([r.shot for r in records]),
            shot_object_pose=np.array([s.object_pose for s in shots]),
            shot_camera_pose=np.array([s.camera_pose for s in shots]),
            shot_estimated_pose=np.array([f.object_pose for f in fe]),
            shot_feature_count=np.array([len(f) for f in fe]),
            shot_feature_poses=np.concatenate([f.poses for f in fe]),
            shot_feature_curvatures=np.concatenate([f.curvatures for f in fe]),
            shot_point_count=np.array([len(f.points) for f in fe]),
            shot_points=np.concatenate([f.points for f in fe]),
            contact_model_link=np.array([lk.value for lk in contact_poses]),
            contact_model_link_pose=np.array(list(contact_poses.values())).reshape(-1, 7),
        ),
    )


@dataclass(frozen=True)
class PushSet:
    """A query-density dataset ready for training, and where it was read from: its shots'
    features and the full-contact link poses of its contact models at hand."""

    path: Path
    dataset: PushDataset

    def __post_init__(self) -> None:
        if self.dataset.shots is None:
            msg = (
                f"dataset {self.path} has no camera shot (a plain `collect` set?); training "
                "needs a query-density set (the training or the validation set)"
            )
            raise ExperimentError(msg)

    @property
    def shots(self) -> ShotData:
        """The dataset's shots (a push set always has them)."""
        assert self.dataset.shots is not None  # checked in __post_init__
        return self.dataset.shots

    @cached_property
    def features(self) -> tuple[SurfaceFeatures, ...]:
        """Each shot's features (world frame)."""
        return self.shots.features()

    @cached_property
    def contact_link_poses(self) -> dict[robot.Link, np.ndarray]:
        """The full-contact link pose ``(7,)`` each contact model is learned from."""
        return self.shots.contact_link_poses()

    @cached_property
    def arrays(self) -> dict[str, np.ndarray]:
        """The dataset's arrays by file key."""
        return self.dataset.to_arrays()

    def __len__(self) -> int:
        return len(self.dataset)

    def training_pushes(
        self, index: Sequence[int] | np.ndarray | None = None
    ) -> list[TrainingPush]:
        """:class:`TrainingPush` records (all, or rows ``index``), features of their shot."""
        d, s = self.dataset, self.shots
        rows = range(len(self)) if index is None else index
        return [
            TrainingPush(
                robot.parse_link(str(d.link[i])),
                s.link_pose[i],
                Action(float(d.twist[i, 0]), float(d.twist[i, 1]), float(d.duration[i])),
                float(d.friction[i]),
                d.object_start[i],
                d.object_end[i],
                features=self.features[int(s.shot_index[i])],
            )
            for i in rows
        ]


def load_push_set(path: str | os.PathLike[str]) -> PushSet:
    """Read a query-density dataset for training; :class:`ExperimentError` (a
    :class:`~pioneer_push_predictor.experiments.errors.DatasetError` for a bad file) when
    it is not one of this format version."""
    path = Path(path)
    return PushSet(path, PushDataset.load(path))


def save_push_set(
    dataset: PushDataset, path: str | os.PathLike[str], plan: PushSetPlan | None, seed: int
) -> dict:
    """Write a query-density dataset and a ``.json`` summary (with ``seed`` and ``plan``)
    beside it; returns the summary."""
    if dataset.contact_source is not ContactSource.QUERY_DENSITY:
        msg = "save_push_set writes query-density datasets; use PushDataset.save"
        raise ExperimentError(msg)
    extra = {"seed": int(seed), "plan": asdict(plan) if plan is not None else None}
    return dataset.save(path, extra)


def push_set_is_current(path: str | os.PathLike[str], plan: PushSetPlan, seed: int) -> bool:
    """Was the dataset at ``path`` made by ``plan`` with ``seed`` (as its ``.json`` summary
    says)? False when either file is missing or unreadable: a stale set is then made
    again rather than trained on."""
    path = Path(path)
    summary = path.with_suffix(".json")
    if not path.exists() or not summary.exists():
        return False
    try:
        recorded = json.loads(summary.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    wanted = json.loads(json.dumps(asdict(plan)))
    made = recorded.get("plan")
    if not isinstance(made, dict):
        return False
    # A field the set's plan predates counts as at its default.
    defaults = json.loads(json.dumps(asdict(PushSetPlan())))
    made = {k: made.get(k, defaults[k]) for k in wanted}
    return bool(recorded.get("seed") == int(seed) and made == wanted)


def select_pushes(push_set: PushSet, max_pushes: int | None, seed: int = 0) -> np.ndarray:
    """Row indices of at most ``max_pushes`` pushes, spread evenly over links and, within a
    link, over contacts (round robin in a seeded contact order; each contact's pushes in a
    seeded order that cycles through its actions). ``None``: every push."""
    n = len(push_set)
    if max_pushes is None or max_pushes >= n:
        return np.arange(n)
    if max_pushes < 1:
        msg = f"max_pushes must be at least 1, got {max_pushes}"
        raise ExperimentError(msg)
    gen = np.random.default_rng(seed)
    d, s = push_set.dataset, push_set.shots
    links = sorted(set(d.link.tolist()))
    quota = np.full(len(links), max_pushes // len(links))
    quota[: max_pushes % len(links)] += 1
    chosen = []
    for link, q in zip(links, quota, strict=True):
        rows = np.flatnonzero(d.link == link)
        contacts = np.unique(d.contact_index[rows])
        contact_rank = dict(
            zip(gen.permutation(contacts).tolist(), range(len(contacts)), strict=True)
        )
        key = np.empty((len(rows), 2))
        for c in contacts:
            mine = rows[d.contact_index[rows] == c]
            twist = d.twist[mine]
            _, action_id = np.unique(twist, axis=0, return_inverse=True)
            action_order = gen.permutation(action_id.max() + 1)[action_id.ravel()]
            repeat = s.action_repeat[mine]
            # Within a contact: first one push of each action, then the next repeat, …
            within = repeat * (action_id.max() + 1) + action_order
            pos = np.searchsorted(rows, mine)
            key[pos, 0] = within
            key[pos, 1] = contact_rank[c]
        order = np.lexsort((key[:, 1], key[:, 0]))
        chosen.append(rows[order[:q]])
    return np.sort(np.concatenate(chosen))
