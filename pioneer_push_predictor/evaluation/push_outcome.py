"""One push as the demo reports it and the pictures show it: the object's true start and
final poses, the predictions (best first), the paper's baseline, scored with
:func:`pioneer_push_predictor.metrics.pose_errors`. Poses ``[x, y, z, qx, qy, qz, qw]`` in
odom, as lists (the record goes to JSON as it is)."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from pioneer_push_predictor.learning import STRAIGHT, TURN_LEFT, TURN_RIGHT, Action
from pioneer_push_predictor.metrics import pose_errors

#: The paper's pushes by name: 0.1 m/s for 4 s, straight or turning ±10°/s.
NAMED_ACTIONS: dict[str, Action] = {"straight": STRAIGHT, "left": TURN_LEFT, "right": TURN_RIGHT}


def parse_twist(text: str) -> tuple[float, float, float]:
    """``V:W_DEG:T`` (m/s, deg/s, s) → ``(v, ω rad/s, T)``; :class:`ValueError` unless it is
    three numbers separated by colons (their ranges are the caller's to check)."""
    parts = text.split(":")
    if len(parts) != 3:
        raise ValueError(text)
    v, w, t = (float(x) for x in parts)
    return v, float(np.deg2rad(w)), t


def parse_action_name(name: str) -> Action:
    """The action of a push named ``name``: one of :data:`NAMED_ACTIONS` or ``V:W_DEG:T``
    (m/s, deg/s, s; e.g. ``0.15:7:3``); :class:`ValueError` for anything else."""
    if name in NAMED_ACTIONS:
        return NAMED_ACTIONS[name]
    try:
        v, w, t = parse_twist(name)
    except ValueError:
        msg = f"a push is straight, left, right or V:W_DEG:T (e.g. 0.15:7:3), got {name!r}"
        raise ValueError(msg) from None
    if not (np.isfinite([v, w, t]).all() and v > 0.0 and t > 0.0):
        msg = f"a push V:W_DEG:T needs finite values, V > 0 and T > 0, got {name!r}"
        raise ValueError(msg)
    return Action(v, w, t)


def action_named(name: str) -> Action:
    """The action of a push named ``name`` (:func:`parse_action_name`); a name that is
    neither is drawn as a straight push."""
    try:
        return parse_action_name(name)
    except ValueError:
        return STRAIGHT


def errors_of(predicted: list[float], truth: list[float]) -> dict[str, float]:
    """``{"d_lin", "d_ang", "d_norm"}`` of one predicted final pose against the true one."""
    errors = pose_errors(np.asarray(truth), np.asarray(predicted))
    return {key: float(value[0]) for key, value in errors._asdict().items()}


@dataclass(frozen=True)
class PushOutcome:
    """One push; ``predictions`` in the true object frame (the predicted motions applied to
    the true start pose), best first; ``ours`` / ``base`` the errors of the best prediction
    and of the baseline (:meth:`scored`); ``picture`` the file drawn of it."""

    object: str
    action: str
    link: str
    friction: float
    initial: list[float]
    truth: list[float]
    predictions: list[list[float]]
    log_likelihoods: list[float]
    baseline: list[float]
    link_pose: list[float]
    robot_pose: list[float]
    features_xy: list[list[float]] = field(default_factory=list)
    compute_time: float = 0.0
    ours: dict[str, float] = field(default_factory=dict)
    base: dict[str, float] = field(default_factory=dict)
    picture: str = ""

    def scored(self) -> PushOutcome:
        """This outcome with ``ours`` and ``base`` filled in."""
        return replace(
            self,
            ours=errors_of(self.predictions[0], self.truth),
            base=errors_of(self.baseline, self.truth),
        )


def outcome_table(outcomes: list[PushOutcome]) -> str:
    """The errors of every push, ours against the baseline, and the mean ``d_norm``."""
    head = (
        f"{'object':<26}{'push':<10}{'link':<7}"
        f"{'d_lin ours':>11}{'base':>8}{'d_ang ours':>12}{'base':>8}"
        f"{'d_norm ours':>13}{'base':>8}  better"
    )
    lines = [head, "-" * len(head)]
    for o in outcomes:
        lines.append(
            f"{o.object:<26}{o.action:<10}{o.link:<7}"
            f"{o.ours['d_lin']:>11.3f}{o.base['d_lin']:>8.3f}"
            f"{o.ours['d_ang']:>12.4f}{o.base['d_ang']:>8.4f}"
            f"{o.ours['d_norm']:>13.3f}{o.base['d_norm']:>8.3f}  "
            f"{'ours' if o.ours['d_norm'] < o.base['d_norm'] else 'baseline'}"
        )
    if outcomes:
        ours = np.mean([o.ours["d_norm"] for o in outcomes])
        base = np.mean([o.base["d_norm"] for o in outcomes])
        lines.append("-" * len(head))
        lines.append(f"{'mean d_norm':<43}{'':>38}{ours:>13.3f}{base:>8.3f}")
    return "\n".join(lines)
