"""Training pushes from recorded bags (pure core): a team trains on its own robot's pushes.

:func:`training_push_from_recorded` turns one
:class:`~pioneer_push_predictor.bags.pushes.RecordedPush` into a
:class:`~pioneer_push_predictor.learning.TrainingPush`:

- **features** from the shot before the push, with the camera at the robot's pose at the
  shot's stamp composed with the mount (``odom_T_optical = odom_T_base ∘ base_T_optical``);
- the **link**: given, or the bumper link nearest the segmented object with the robot at its
  start pose (:func:`~pioneer_push_predictor.bags.pushes.link_distances`); it must be within
  ``max_link_gap`` of the object, else the push was no contact push;
- its **pose** from the robot's start pose (``/odom``), the **action** from the commanded
  twist and how long it was held: the number of commands times their period (the median gap
  between them; robust to a first message delayed in transport — the sample bags' first
  gap is 43 ms, not 100), rounded to ``duration_step``, so that pushes of one action fall
  in one motion model whatever the jitter;
- the object's pose **before/after** from ``/object/ground_truth`` when both are recorded,
  else both from the shots (paper §V-B: centroid and covariance axes of the visible points;
  never one of each, they are different frames). The "after" estimate's yaw is taken modulo
  90° nearest the "before" one (the covariance axes of a near-square object may swap), so
  a push is assumed to turn the object by less than :data:`MAX_SHOT_TURN`.
- **friction** is unknown on a robot: NaN. Motion models do not use it (friction is
  marginalised over the training pushes, :mod:`~pioneer_push_predictor.learning.motion`).

A push that cannot be used raises :class:`PushSkippedError` with a :class:`SkipReason`;
:func:`training_pushes_from_bags` collects them per bag into a :class:`BagPushes` summary.
:func:`train_from_bags` keeps the base model's contact models (the paper learns them from
the one training shot in simulation) and learns the motion models from the pushes: a
discrete model per (link, action) recorded, and — where a link's pushes hold more than one
twist or duration — an action-conditioned model per (link, kind) over all of them
(:mod:`~pioneer_push_predictor.learning.actions`), answering any action inside the range
they span (the smallest range holding the recorded actions; a robot driven by hand gives
each push its own twist and duration).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from pathlib import Path

import numpy as np

from pioneer_push_predictor import robot
from pioneer_push_predictor.bags import BagError, BagReader
from pioneer_push_predictor.bags import find_bags as find_bag_paths
from pioneer_push_predictor.bags.pushes import (
    CMD_TIMEOUT_S,
    DEFAULT_TOPICS,
    NS_PER_S,
    PushTopics,
    RecordedPush,
    RecordedShot,
    extract_pushes,
    link_distances,
    odometry_hint,
)
from pioneer_push_predictor.bags.reader import Warn
from pioneer_push_predictor.camera import CameraMount
from pioneer_push_predictor.features import SurfaceFeatures, extract_features
from pioneer_push_predictor.features.errors import FeaturesError
from pioneer_push_predictor.geometry import compose, quat_from_yaw, quat_multiply, yaw_from_quat
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.learning import (
    Action,
    ActionBandwidths,
    MotionKind,
    PushModel,
    TrainingPush,
    train_action_motion_models,
    train_motion_models,
)
from pioneer_push_predictor.learning.errors import LearningError
from pioneer_push_predictor.learning.query import choose_contact_frame, environment_log_q
from pioneer_push_predictor.rng import RngLike, as_generator
from pioneer_push_predictor.training.errors import TrainingError

#: A link farther than this (m) from the object at the start does not push it.
MAX_LINK_GAP = 0.03
#: Recorded durations are rounded to this (s): the driver's command period.
DURATION_STEP = 0.1
#: Object poses from shots assume a push turns the object by less than this (rad).
MAX_SHOT_TURN = np.pi / 4


class SkipReason(Enum):
    """Why a recorded push is not used for training."""

    NO_SHOT = "no camera shot before the push"
    NO_ODOMETRY = "no odometry pose at the start or at the shot"
    OBJECT_NOT_FOUND = "no object in the shot before the push"
    NO_OBJECT_AFTER = "no object pose after the push (no ground truth, no usable shot after)"
    LINK_NOT_TOUCHING = "no link touches the object at the start"
    NO_CONTACT_MODEL = "the base model has no contact model for the pushing link"


class PushSkippedError(TrainingError):
    """A recorded push that cannot be used; ``reason`` says why, the message the details."""

    def __init__(self, reason: SkipReason, detail: str) -> None:
        super().__init__(f"{reason.value}: {detail}" if detail else reason.value)
        self.reason = reason
        self.detail = detail


@dataclass(frozen=True)
class SkippedPush:
    """One push not used: its bag, its index in the bag, the reason and the details."""

    bag: str
    index: int
    reason: SkipReason
    detail: str


@dataclass(frozen=True)
class BagPushes:
    """Training pushes from bags: ``pushes`` with ``used`` ``(bag, index)`` beside them, the
    ``skipped`` ones with their reasons, and every bag read with its push count."""

    pushes: tuple[TrainingPush, ...] = ()
    used: tuple[tuple[str, int], ...] = ()
    skipped: tuple[SkippedPush, ...] = ()
    bags: dict[str, int] = field(default_factory=dict)

    def summary(self) -> dict:
        """Counts for the model's ``.json``: used/skipped, per reason, per link and action."""
        reasons: dict[str, int] = {}
        for s in self.skipped:
            reasons[s.reason.name.lower()] = reasons.get(s.reason.name.lower(), 0) + 1
        groups: dict[str, int] = {}
        for p in self.pushes:
            key = f"{p.link.value}: {p.action.describe()}"
            groups[key] = groups.get(key, 0) + 1
        return {
            "bags": dict(self.bags),
            "pushes_found": len(self.pushes) + len(self.skipped),
            "pushes_used": len(self.pushes),
            "pushes_skipped": len(self.skipped),
            "skipped_by_reason": reasons,
            "used_by_link_and_action": groups,
            "skipped": [
                {"bag": s.bag, "index": s.index, "reason": s.reason.name.lower(), "why": s.detail}
                for s in self.skipped
            ],
        }


def camera_pose_of(shot: RecordedShot, mount: CameraMount | None = None) -> FloatArray:
    """``(7,)`` ``odom_T_optical`` of a shot: the robot's pose at its stamp ∘ the mount."""
    if shot.robot_pose is None:
        raise PushSkippedError(SkipReason.NO_ODOMETRY, f"shot at {shot.stamp:.3f} s")
    mount = mount if mount is not None else CameraMount()
    return compose(shot.robot_pose, mount.base_T_optical)


def shot_features(
    shot: RecordedShot, mount: CameraMount | None = None, rng: RngLike = 0
) -> SurfaceFeatures:
    """The object's :class:`~pioneer_push_predictor.features.SurfaceFeatures` in one shot
    (odom); :class:`PushSkippedError` (``OBJECT_NOT_FOUND``) when there is no object in it."""
    try:
        return extract_features(shot.points, camera_pose_of(shot, mount), rng=rng)
    except FeaturesError as err:
        detail = f"shot at {shot.stamp:.3f} s: {err}"
        raise PushSkippedError(SkipReason.OBJECT_NOT_FOUND, detail) from err


def _same_frame_after(before: FloatArray, after: FloatArray) -> FloatArray:
    """``after`` turned about its z by the multiple of 90° that brings its yaw nearest
    ``before``'s (covariance axes are defined up to sign, and swap on square objects)."""
    turn = float(yaw_from_quat(after[3:]) - yaw_from_quat(before[3:]))
    quarters = np.round(np.angle(np.exp(1j * turn)) / (np.pi / 2))
    out = np.array(after, dtype=np.float64)
    out[3:] = quat_multiply(out[3:], quat_from_yaw(-quarters * np.pi / 2))
    return out


def training_push_from_recorded(
    push: RecordedPush,
    link: robot.Link | str | None = None,
    mount: CameraMount | None = None,
    max_link_gap: float = MAX_LINK_GAP,
    duration_step: float = DURATION_STEP,
    rng: RngLike = 0,
    links: Iterable[robot.Link] | None = None,
    held_s: float | None = None,
) -> TrainingPush:
    """One recorded push as a training push (rules in the module docstring).

    ``link``: the pushing link, or None for the nearest; ``links``: the links a model
    exists for (the nearest is looked for among them; a given link must be one of them);
    ``held_s``: how long the command was held (default ``push.duration``, see
    :func:`held_duration`).

    Raises:
        PushSkippedError: the push cannot be used; ``reason`` says why.
    """
    gen = as_generator(rng)
    if push.shot_before is None:
        raise PushSkippedError(SkipReason.NO_SHOT, "")
    if push.robot_start is None:
        raise PushSkippedError(SkipReason.NO_ODOMETRY, "none at or before the push's start")
    features = shot_features(push.shot_before, mount, gen)
    allowed = tuple(links) if links is not None else tuple(robot.Link)
    distances = link_distances(features.points, push.robot_start)
    if link is None:
        chosen = min(allowed, key=distances.__getitem__)
    else:
        chosen = robot.parse_link(link)
        if chosen not in allowed:
            known = ", ".join(lk.value for lk in allowed)
            raise PushSkippedError(SkipReason.NO_CONTACT_MODEL, f"{chosen.value} (has {known})")
    if distances[chosen] > max_link_gap:
        detail = (
            f"the {chosen.value} link is {distances[chosen]:.3f} m from the object "
            f"(at most {max_link_gap:g} m)"
        )
        raise PushSkippedError(SkipReason.LINK_NOT_TOUCHING, detail)
    if push.object_before is not None and push.object_after is not None:
        start, end = push.object_before, push.object_after
    else:
        if push.shot_after is None:
            raise PushSkippedError(SkipReason.NO_OBJECT_AFTER, "")
        try:
            after = shot_features(push.shot_after, mount, gen)
        except PushSkippedError as err:
            raise PushSkippedError(SkipReason.NO_OBJECT_AFTER, err.detail) from err
        start = features.object_pose
        end = _same_frame_after(start, after.object_pose)
    held = push.duration if held_s is None else held_s
    steps = max(1, round(held / duration_step))
    vx, wz = (float(v) for v in push.twist)
    return TrainingPush(
        chosen,
        robot.link_pose_from_base(push.robot_start, chosen),
        Action(vx, wz, steps * duration_step),
        float("nan"),  # unknown on a robot; motion models marginalise it
        start,
        end,
        features=features,
    )


def held_duration(push: RecordedPush, cmd_times_ns: Sequence[int]) -> float:
    """Seconds ``push``'s command was held: its command count times the median gap between
    its commands (``cmd_times_ns``: every ``cmd_vel`` receive time of the bag, sorted);
    ``push.duration`` for a lone command."""
    times = np.asarray(cmd_times_ns, dtype=np.int64)
    mine = times[(times >= push.start_ns) & (times < push.end_ns)]
    if push.commands < 2 or len(mine) < 2:
        return push.duration
    return push.commands * float(np.median(np.diff(mine))) / NS_PER_S


def find_bags(paths: Iterable[Path | str]) -> list[Path]:
    """Every bag named (:func:`pioneer_push_predictor.bags.find_bags`): a bag folder, a folder
    of storage files or one ``.mcap``/``.db3`` file is a bag; another folder holds bags.

    Raises:
        TrainingError: a path does not exist, or a folder holds no bag.
    """
    try:
        return find_bag_paths(paths)
    except BagError as err:
        raise TrainingError(str(err)) from err


def training_pushes_from_bags(
    paths: Iterable[Path | str],
    link: robot.Link | str | None = None,
    links: Iterable[robot.Link] | None = None,
    topics: PushTopics = DEFAULT_TOPICS,
    mount: CameraMount | None = None,
    max_link_gap: float = MAX_LINK_GAP,
    duration_step: float = DURATION_STEP,
    timeout_s: float = CMD_TIMEOUT_S,
    seed: int = 0,
    progress: Callable[[int], None] | None = None,
    warn: Warn | None = None,
) -> BagPushes:
    """The training pushes of every push in ``paths`` (see :func:`find_bags`), in order.

    Push ``i`` of bag ``b`` is processed with the generator seeded by ``(seed, b, i)``: its
    features do not depend on which other pushes are used. ``progress(n)`` is called after
    each push with the number done; ``warn(line)`` with each bag's warnings (e.g. fewer
    messages than its ``metadata.yaml`` declares).

    Raises:
        TrainingError: a bag is missing or cannot be read (naming it and the problem).
    """
    allowed = tuple(links) if links is not None else None
    pushes, used, skipped, bag_counts = [], [], [], {}
    for b, bag in enumerate(find_bags(paths)):
        try:
            with BagReader(bag, warn=warn) as reader:
                recorded = extract_pushes(reader, topics, timeout_s)
                cmd_times = [m.timestamp_ns for m in reader.messages([topics.cmd_vel])]
                no_odometry = odometry_hint(reader, topics)
        except BagError as err:
            msg = f"cannot train from bag {bag}: {err}"
            raise TrainingError(msg) from err
        bag_counts[str(bag)] = len(recorded)
        for push in recorded:
            gen = np.random.default_rng([seed, b, push.index])
            try:
                pushes.append(
                    training_push_from_recorded(
                        push,
                        link,
                        mount,
                        max_link_gap,
                        duration_step,
                        gen,
                        allowed,
                        held_duration(push, cmd_times),
                    )
                )
                used.append((str(bag), push.index))
            except PushSkippedError as err:
                detail = err.detail
                if err.reason is SkipReason.NO_ODOMETRY and no_odometry:
                    detail = no_odometry
                skipped.append(SkippedPush(str(bag), push.index, err.reason, detail))
            if progress is not None:
                progress(1)
    return BagPushes(tuple(pushes), tuple(used), tuple(skipped), bag_counts)


def without_environment(push: TrainingPush, base: PushModel, rng: RngLike = None) -> TrainingPush:
    """``push`` with its contact frame chosen now and no features, when its features have
    too few points near the ground for the object–environment frames (the camera saw only
    the object's top): it then trains the robot–object motion model only. Other pushes are
    returned as they are."""
    s = base.settings
    if push.features is None:
        return push
    candidates, _ = environment_log_q(base.environment_model, push.features, s.contact)
    if len(candidates) >= s.motion.oe_frames_per_push:
        return push
    cf = choose_contact_frame(
        base.contact_models[push.link], push.features, push.link_pose, s.query, s.contact,
        as_generator(rng),
    )  # fmt: skip
    return replace(push, features=None, contact_frame=cf.frame, curvature=cf.r)


def conditioned_links(pushes: Sequence[TrainingPush]) -> list[robot.Link]:
    """Links whose forward pushes (speed > 0) hold more than one action: they get an
    action-conditioned motion model."""
    actions: dict[robot.Link, set[tuple[float, ...]]] = {}
    for p in pushes:
        if p.action.linear_x > 0.0 and p.action.duration > 0.0:
            actions.setdefault(p.link, set()).add(tuple(round(x, 9) for x in p.action))
    return [link for link, acts in actions.items() if len(acts) > 1]


def train_from_bags(
    base: PushModel,
    pushes: Sequence[TrainingPush],
    seed: int = 0,
    info: dict | None = None,
    action_bandwidths: ActionBandwidths | None = None,
) -> PushModel:
    """A model with ``base``'s contact models and settings and motion models learned from
    ``pushes`` (every (link, action) among them; the base model's motion models are not
    kept), plus an action-conditioned model per (link, kind) for the links of
    :func:`conditioned_links` (``action_bandwidths``: its action kernel; default the base
    model's action-conditioned models', else the defaults). Pushes without features near the
    ground train the robot–object models only (:func:`without_environment`);
    ``info["environment_pushes"]`` counts the others, ``info["action_models"]`` gives the
    ranges of the action-conditioned models.

    Raises:
        TrainingError: no pushes, or the learning core refuses them.
    """
    if not pushes:
        msg = "no usable pushes in the bags: nothing to learn motion models from"
        raise TrainingError(msg)
    s = base.settings
    gen = as_generator(seed)
    try:
        missing = sorted({p.link.value for p in pushes} - {k.value for k in base.contact_models})
        if missing:
            msg = f"the base model has no contact model for the {', '.join(missing)} link"
            raise TrainingError(msg)
        ready = [without_environment(p, base, np.random.default_rng([seed, i]))
                 for i, p in enumerate(pushes)]  # fmt: skip
        motion = train_motion_models(
            ready, base.contact_models, base.environment_model, s.motion, s.contact, s.query,
            gen,
        )  # fmt: skip
        links = conditioned_links(ready)
        varied = [p for p in ready if p.link in links and p.action.linear_x > 0.0]
        conditioned = []
        if varied:
            from pioneer_push_predictor.learning import action_models

            present = action_models(base.motion_models)
            bandwidths = action_bandwidths or (
                present[0].action_bandwidths if present else ActionBandwidths()
            )
            conditioned = train_action_motion_models(
                varied, base.contact_models, base.environment_model, s.motion, s.contact,
                s.query, np.random.default_rng([seed, 15]), bandwidths=bandwidths,
            )  # fmt: skip
    except LearningError as err:
        msg = f"training on the bags' pushes failed: {err}"
        raise TrainingError(msg) from err
    provenance = dict(info or {})
    provenance["environment_pushes"] = sum(p.features is not None for p in ready)
    if conditioned:
        provenance["action_models"] = {
            "train_pushes": len(varied),
            "ranges": {m.link.value: m.action_range.describe() for m in conditioned
                       if m.kind is MotionKind.ROBOT},
        }  # fmt: skip
    motion = list(motion) + list(conditioned)
    return PushModel(
        dict(base.contact_models), base.environment_model, tuple(motion), s, int(seed),
        provenance,
    )  # fmt: skip
