"""Pictures of single pushes (as the paper's Fig. 3): a top view of the robot at the start,
its link, the commanded path, the object before the push, its true final pose, the
predictions (the likelier, the darker), the best one and the baseline. Used by the demo and
the studies; the evaluation's summary plots are in :mod:`pioneer_push_predictor.evaluation.report`.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from pioneer_push_predictor.evaluation.push_outcome import PushOutcome, action_named
from pioneer_push_predictor.geometry import pose_to_se2
from pioneer_push_predictor.robot import BODY_FRONT, BODY_REAR, BODY_SIZE, LINKS, Link

#: Points along the drawn commanded path.
PATH_POINTS = 50
#: Margin around everything drawn (m).
MARGIN = 0.08


def outline_world(outline: np.ndarray, pose: Any) -> np.ndarray:
    """A closed ``(K+1, 2)`` polygon: the ``(K, 2)`` outline (body frame) placed at ``pose``."""
    x, y, yaw = pose_to_se2(np.asarray(pose, dtype=np.float64))
    c, s = math.cos(yaw), math.sin(yaw)
    pts = outline @ np.array([[c, s], [-s, c]]) + np.array([x, y])
    return np.vstack([pts, pts[:1]])


def commanded_path(outcome: PushOutcome) -> tuple[np.ndarray, np.ndarray]:
    """``x``, ``y`` ``(PATH_POINTS,)`` of a point just ahead of the bumper's centre while the
    push's twist is held from the robot's start pose (a unicycle)."""
    action = action_named(outcome.action)
    speed, wz = action.linear_x, action.angular_z
    x0, y0, yaw0 = pose_to_se2(np.asarray(outcome.robot_pose))
    t = np.linspace(0.0, action.duration, PATH_POINTS)
    yaw = yaw0 + wz * t
    if abs(wz) > 1e-9:
        bx = x0 + speed / wz * (np.sin(yaw) - np.sin(yaw0))
        by = y0 - speed / wz * (np.cos(yaw) - np.cos(yaw0))
    else:
        bx, by = x0 + speed * t * np.cos(yaw0), y0 + speed * t * np.sin(yaw0)
    reach = BODY_FRONT + 0.05
    return bx + reach * np.cos(yaw), by + reach * np.sin(yaw)


def draw_push(outcome: PushOutcome, outline: np.ndarray, path: Path) -> Path:
    """Draw a scored ``outcome`` (object outline ``(K, 2)``, body frame) into ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    fig, ax = plt.subplots(figsize=(9.0, 6.0), dpi=110)
    link = Link(outcome.link)
    robot = np.asarray(outcome.robot_pose)
    body = np.array([[BODY_FRONT, -0.5], [BODY_FRONT, 0.5], [-BODY_REAR, 0.5],
                     [-BODY_REAR, -0.5]]) * np.array([1.0, BODY_SIZE[1]])  # fmt: skip
    ax.add_patch(Polygon(outline_world(body, robot)[:-1], closed=True, fc="#c8d3f0",
                         ec="#5060a0", lw=1.0, label="robot at the start"))  # fmt: skip
    g = LINKS[link]
    plate = np.array([[0.0, -0.5], [0.0, 0.5], [-1.0, 0.5], [-1.0, -0.5]]) * g.size[:2]
    ax.add_patch(Polygon(outline_world(plate, outcome.link_pose)[:-1], closed=True,
                         fc="#1f4fff", ec="#1f4fff", label=f"{link.value} link"))  # fmt: skip
    action = action_named(outcome.action)
    px, py = commanded_path(outcome)
    ax.plot(px, py, color="#5060a0", lw=1.5,
            label=f"commanded path ({action.linear_x * action.duration:g} m)")  # fmt: skip
    ax.annotate("", xy=(px[-1], py[-1]), xytext=(px[-3], py[-3]),
                arrowprops={"arrowstyle": "->", "color": "#5060a0", "lw": 1.5})  # fmt: skip
    start = outline_world(outline, outcome.initial)
    ax.fill(start[:, 0], start[:, 1], fc="#bbbbbb", ec="#444444", lw=1.2,
            label="object before the push")  # fmt: skip
    if outcome.features_xy:
        f = np.asarray(outcome.features_xy)
        ax.plot(f[:, 0], f[:, 1], ".", ms=2.0, color="#333333", label="surface features")
    ll = np.asarray(outcome.log_likelihoods)
    weight = np.exp(ll - ll.max())
    for i in reversed(range(1, len(outcome.predictions))):
        p = outline_world(outline, outcome.predictions[i])
        ax.plot(p[:, 0], p[:, 1], color="#ff8c00", lw=0.8, alpha=0.25 + 0.6 * weight[i],
                label="other predictions" if i == 1 else None)  # fmt: skip
    best = outline_world(outline, outcome.predictions[0])
    ax.plot(best[:, 0], best[:, 1], color="#d62728", lw=2.2,
            label=f"best prediction (d_norm {outcome.ours['d_norm']:.3f})")  # fmt: skip
    base = outline_world(outline, outcome.baseline)
    ax.plot(base[:, 0], base[:, 1], "--", color="#7f3fbf", lw=1.6,
            label=f"baseline (d_norm {outcome.base['d_norm']:.3f})")  # fmt: skip
    truth = outline_world(outline, outcome.truth)
    ax.plot(truth[:, 0], truth[:, 1], color="#2ca02c", lw=2.6, label="true final pose")
    for pose, colour in ((outcome.initial, "#444444"), (outcome.truth, "#2ca02c"),
                         (outcome.predictions[0], "#d62728")):  # fmt: skip
        ax.plot(pose[0], pose[1], "+", color=colour, ms=9, mew=1.5)
    pts = np.vstack([start, truth, best, base, outline_world(body, robot)])
    lo, hi = pts.min(axis=0) - MARGIN, pts.max(axis=0) + MARGIN
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.set_xlabel("x in odom (m)")
    ax.set_ylabel("y in odom (m)")
    ax.set_title(
        f"{outcome.object}: {outcome.action} push with the {link.value} link "
        f"(friction {outcome.friction:.2f})",
        fontsize=10,
    )
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)
    ours, base_err = outcome.ours, outcome.base
    notes = (
        f"best prediction: d_lin {ours['d_lin']:.3f} m, d_ang {ours['d_ang']:.4f}\n"
        f"baseline:        d_lin {base_err['d_lin']:.3f} m, d_ang {base_err['d_ang']:.4f}\n"
        f"{len(outcome.predictions)} predictions, {outcome.compute_time * 1000:.0f} ms"
    )
    ax.text(1.02, 0.02, notes, transform=ax.transAxes, fontsize=7.5, family="monospace",
            va="bottom")  # fmt: skip
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path
