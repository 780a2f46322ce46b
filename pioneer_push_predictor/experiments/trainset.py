"""The paper's training and validation sets on the training cube (§V-A), as datasets.

:func:`make_push_set` takes one camera shot of the cube per pose in the plan, learns the
robot–object contact models from the first shot with each link in full contact with the
face the camera sees best, draws feasible contacts from their query densities on every
shot (:func:`~pioneer_push_predictor.experiments.pushes.feasible_contacts`) and pushes from
each with every action of the link's action set, ``repeats`` times with sampled friction.

- :data:`TRAINING_PLAN`: one shot, 100 contacts per link, 5 repeats → 1,500 front + 1,000
  side pushes (the paper's 2,500).
- :data:`VALIDATION_PLAN`: two other cube poses seen from other headings, 25 contacts per
  link and shot, 4 repeats → 1,000 pushes (the paper's validation set size).

Datasets use the format of ``pioneer-push collect`` (see
:mod:`pioneer_push_predictor.commands.collect`) plus the keys of :data:`SHOT_KEYS`, which
make them self-contained for training: the shots' features and the full-contact link poses
the contact models are learned from.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from pioneer_push_predictor import robot
from pioneer_push_predictor.experiments.collect import FORMAT_VERSION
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
    Action,
    ContactSettings,
    QuerySettings,
    TrainingPush,
    learn_robot_contact_model,
)
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.rng import as_generator
from pioneer_push_predictor.sim import World, load_object
from pioneer_push_predictor.sim.world import CONTROL_DT

#: Keys a query-density dataset adds to the ``collect`` format (S shots, L links).
SHOT_KEYS = {
    "contact_source": "() str: 'query_density' (this module) or 'face_middle' (collect)",
    "link_pose": "(N, 7) the pushing link's world pose at t = 0",
    "action_repeat": "(N,) int, which repetition of the (contact, action)",
    "shot_index": "(N,) int, the shot the push starts from",
    "shot_object_pose": "(S, 7) the object's true pose at each shot",
    "shot_camera_pose": "(S, 7) camera_depth_optical_frame pose at each shot",
    "shot_estimated_pose": "(S, 7) the features' object-pose estimate",
    "shot_feature_count": "(S,) int, features per shot (rows of the next two, in order)",
    "shot_feature_poses": "(F, 7) feature frames (world)",
    "shot_feature_curvatures": "(F, 2) curvature descriptors",
    "shot_point_count": "(S,) int, object points per shot",
    "shot_points": "(P, 3) segmented object points (world)",
    "contact_model_link": "(L,) str, links with a learned contact model",
    "contact_model_link_pose": "(L, 7) full-contact link pose on shot 0 it was learned from",
}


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
    friction_range: tuple[float, float] = (0.15, 0.35)
    contact: ContactSettings = field(default_factory=ContactSettings)
    query: QuerySettings = field(default_factory=QuerySettings)
    #: Hidden physics of the pushes and shots: ``nominal`` or ``perturbed``.
    world: str = "nominal"


TRAINING_PLAN = PushSetPlan()
VALIDATION_PLAN = PushSetPlan(
    shots=(ShotPlan(0.9, 0.6, -0.6, 0.5), ShotPlan(1.5, -0.4, 1.1, -0.25)),
    contacts_per_link=25,
    repeats=4,
)


def make_push_set(
    plan: PushSetPlan = TRAINING_PLAN, seed: int = 0, options: RunOptions | None = None
) -> dict[str, np.ndarray]:
    """Generate the pushes of ``plan`` and return the dataset's arrays."""
    spec = load_object(plan.obj)
    world = World(spec, tuple(plan.friction_range), world=plan.world)
    root = np.random.SeedSequence(seed)
    shot_seeds = root.spawn(len(plan.shots))
    links = [robot.parse_link(lk) for lk in plan.links]
    for link in links:
        if link not in ACTION_SETS:
            msg = f"no action set for the {link.value} link; use one of front, side"
            raise ExperimentError(msg)
    shots: list[Shot] = []
    records: list[PushRecord] = []
    contact_poses: dict[robot.Link, np.ndarray] = {}
    models = {}
    for s, (sp, ss) in enumerate(zip(plan.shots, shot_seeds, strict=True)):
        gen = as_generator(np.random.default_rng(ss))
        shot = take_shot(world, object_pose_on_ground(world, sp.x, sp.y, sp.yaw), sp.heading, gen)
        shots.append(shot)
        if s == 0:
            for link in links:
                contact_poses[link] = full_contact_link_pose(world, shot, link)
                try:
                    models[link] = learn_robot_contact_model(
                        shot.features, contact_poses[link], link, plan.contact
                    )
                except LearningError as err:
                    msg = f"cannot learn the {link.value} contact model: {err}"
                    raise ExperimentError(msg) from err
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
        records += simulate_pushes(world, s, shot, contacts, plan.repeats, options, gen)
    return to_arrays(spec, shots, records, contact_poses)


def to_arrays(spec, shots: Sequence[Shot], records: Sequence[PushRecord], contact_poses) -> dict:
    """The dataset arrays (``collect`` keys + :data:`SHOT_KEYS`) of simulated pushes."""
    n = len(records)
    k = min(len(r.object_trajectory) for r in records)
    contact_ids = {}
    for r in records:
        contact_ids.setdefault((r.shot, r.link, r.contact), len(contact_ids))
    fe = [s.features for s in shots]
    return {
        "format_version": np.array(FORMAT_VERSION),
        "object_name": np.array(spec.name),
        "object_yaml": np.array(spec.text or ""),
        "link": np.array([r.link.value for r in records]),
        "contact_index": np.array([contact_ids[(r.shot, r.link, r.contact)] for r in records]),
        "face_index": np.full(n, -1),
        "twist": np.array([[r.action.linear_x, r.action.angular_z] for r in records]),
        "duration": np.array(
            [round(r.action.duration / CONTROL_DT) * CONTROL_DT for r in records]
        ),
        "friction": np.array([r.friction for r in records]),
        "seed": np.array([r.seed for r in records], dtype=np.int64),
        "robot_start": np.array([r.robot_start for r in records]),
        "object_start": np.array([r.object_start for r in records]),
        "object_end": np.array([r.object_end for r in records]),
        "robot_end": np.array([r.robot_end for r in records]),
        "times": np.arange(k) * 0.1,
        "object_trajectory": np.array([r.object_trajectory[:k] for r in records]),
        "robot_trajectory": np.array([r.robot_trajectory[:k] for r in records]),
        "link_touched": np.array([r.link_touched for r in records]),
        "touched": np.array([r.touched for r in records]),
        "robot_geoms": np.array(records[0].robot_geoms),
        "ground_contact": np.array([r.ground_contact[:k] for r in records]),
        "contact_source": np.array("query_density"),
        "link_pose": np.array([r.link_pose for r in records]),
        "action_repeat": np.array([r.repeat for r in records]),
        "shot_index": np.array([r.shot for r in records]),
        "shot_object_pose": np.array([s.object_pose for s in shots]),
        "shot_camera_pose": np.array([s.camera_pose for s in shots]),
        "shot_estimated_pose": np.array([f.object_pose for f in fe]),
        "shot_feature_count": np.array([len(f) for f in fe]),
        "shot_feature_poses": np.concatenate([f.poses for f in fe]),
        "shot_feature_curvatures": np.concatenate([f.curvatures for f in fe]),
        "shot_point_count": np.array([len(f.points) for f in fe]),
        "shot_points": np.concatenate([f.points for f in fe]),
        "contact_model_link": np.array([lk.value for lk in contact_poses]),
        "contact_model_link_pose": np.array(list(contact_poses.values())).reshape(-1, 7),
    }


@dataclass(frozen=True)
class PushSet:
    """A loaded query-density dataset: its arrays, its shots' features, the pushes."""

    path: Path
    arrays: dict[str, np.ndarray]
    features: tuple[SurfaceFeatures, ...]
    contact_link_poses: dict[robot.Link, np.ndarray]

    def __len__(self) -> int:
        return len(self.arrays["friction"])

    def training_pushes(self, index: Sequence[int] | None = None) -> list[TrainingPush]:
        """:class:`TrainingPush` records (all, or rows ``index``), features of their shot."""
        a = self.arrays
        rows = range(len(self)) if index is None else index
        return [
            TrainingPush(
                robot.parse_link(str(a["link"][i])),
                a["link_pose"][i],
                Action(float(a["twist"][i, 0]), float(a["twist"][i, 1]), float(a["duration"][i])),
                float(a["friction"][i]),
                a["object_start"][i],
                a["object_end"][i],
                features=self.features[int(a["shot_index"][i])],
            )
            for i in rows
        ]


def load_push_set(path: str | Path) -> PushSet:
    """Read a dataset written by :func:`save_push_set`; :class:`ExperimentError` if it is not
    a query-density dataset of this format version."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except FileNotFoundError as err:
        msg = f"dataset {path} does not exist"
        raise ExperimentError(msg) from err
    except (OSError, ValueError) as err:
        msg = f"{path} is not a dataset file ({err})"
        raise ExperimentError(msg) from err
    version = int(arrays.get("format_version", -1))
    if version != FORMAT_VERSION:
        msg = f"dataset {path} has format version {version}, this code reads {FORMAT_VERSION}"
        raise ExperimentError(msg)
    if str(arrays.get("contact_source", "")) != "query_density":
        msg = (
            f"dataset {path} has no camera shot (made by `collect` without --query-density?); "
            "`train` needs one made with `pioneer-push collect --training-set` or "
            "`--validation-set`"
        )
        raise ExperimentError(msg)
    feats, f0, p0 = [], 0, 0
    for s, (nf, npt) in enumerate(
        zip(arrays["shot_feature_count"], arrays["shot_point_count"], strict=True)
    ):
        feats.append(
            SurfaceFeatures(
                arrays["shot_feature_poses"][f0 : f0 + nf],
                arrays["shot_feature_curvatures"][f0 : f0 + nf],
                arrays["shot_estimated_pose"][s],
                arrays["shot_points"][p0 : p0 + npt],
            )
        )
        f0, p0 = f0 + nf, p0 + npt
    contact = {
        robot.parse_link(str(lk)): pose
        for lk, pose in zip(
            arrays["contact_model_link"], arrays["contact_model_link_pose"], strict=True
        )
    }
    return PushSet(path, arrays, tuple(feats), contact)


def save_push_set(
    arrays: dict[str, np.ndarray], path: str | Path, plan: PushSetPlan | None, seed: int
) -> dict:
    """Write the ``.npz`` and a ``.json`` summary beside it; returns the summary."""
    path = Path(path)
    if path.suffix != ".npz":
        msg = f"--out must end in .npz, got {path}"
        raise ExperimentError(msg)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays)
    tmp.replace(path)
    links, counts = np.unique(arrays["link"], return_counts=True)
    moved = np.linalg.norm(arrays["object_end"][:, :2] - arrays["object_start"][:, :2], axis=1)
    summary = {
        "file": str(path),
        "format_version": FORMAT_VERSION,
        "object": str(arrays["object_name"]),
        "contact_source": "query_density",
        "pushes": len(arrays["friction"]),
        "pushes_per_link": {str(k): int(v) for k, v in zip(links, counts, strict=True)},
        "shots": len(arrays["shot_object_pose"]),
        "link_touched_fraction": float(arrays["link_touched"].mean()),
        "object_displacement_mean_m": float(moved.mean()),
        "seed": int(seed),
        "plan": asdict(plan) if plan is not None else None,
    }
    path.with_suffix(".json").write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    return summary


def select_pushes(push_set: PushSet, max_pushes: int | None, seed: int = 0) -> np.ndarray:
    """Row indices of at most ``max_pushes`` pushes, spread evenly over links and, within a
    link, over contacts (round robin in a seeded contact order; each contact's pushes in a
    seeded order that cycles through its actions). ``None``: every push."""
    n = len(push_set)
    if max_pushes is None or max_pushes >= n:
        return np.arange(n)
    if max_pushes < 1:
        msg = f"--max-pushes must be at least 1, got {max_pushes}"
        raise ExperimentError(msg)
    gen = np.random.default_rng(seed)
    a = push_set.arrays
    links = sorted(set(a["link"].tolist()))
    quota = np.full(len(links), max_pushes // len(links))
    quota[: max_pushes % len(links)] += 1
    chosen = []
    for link, q in zip(links, quota, strict=True):
        rows = np.flatnonzero(a["link"] == link)
        contacts = np.unique(a["contact_index"][rows])
        contact_rank = dict(
            zip(gen.permutation(contacts).tolist(), range(len(contacts)), strict=True)
        )
        key = np.empty((len(rows), 2))
        for c in contacts:
            mine = rows[a["contact_index"][rows] == c]
            twist = a["twist"][mine]
            _, action_id = np.unique(twist, axis=0, return_inverse=True)
            action_order = gen.permutation(action_id.max() + 1)[action_id.ravel()]
            repeat = a["action_repeat"][mine]
            # Within a contact: first one push of each action, then the next repeat, …
            within = repeat * (action_id.max() + 1) + action_order
            pos = np.searchsorted(rows, mine)
            key[pos, 0] = within
            key[pos, 1] = contact_rank[c]
        order = np.lexsort((key[:, 1], key[:, 0]))
        chosen.append(rows[order[:q]])
    return np.sort(np.concatenate(chosen))
