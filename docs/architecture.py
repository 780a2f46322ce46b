"""Draw docs/architecture.png: the layers of pioneer_push_predictor (matplotlib only).

    .venv/bin/python docs/architecture.py          # rewrites docs/architecture.png

Each band is a layer; a module imports from its own band or from bands below it, never from
a band above (test/test_layering.py checks the same order on the source).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

#: Bottom to top: (band title, [(module, what it holds), ...]).
LAYERS: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = (
    (
        "foundations",
        (
            ("geometry", "SE(3)/SE(2) on numpy"),
            ("rng", "seeds → Generators"),
            ("robot", "Pioneer 3-DX, bumper links"),
            ("camera", "Kinect intrinsics, mount"),
        ),
    ),
    (
        "perception, densities, simulation",
        (
            ("features", "depth shot → surface features"),
            ("density", "kernels, product KDEs"),
            ("sim", "MuJoCo world, object files"),
        ),
    ),
    (
        "the method",
        (
            ("learning", "contact/motion models, query density, product of experts"),
            ("bags", "rosbag2 files, pushes from bags"),
        ),
    ),
    (
        "predictors, experiments, metrics",
        (
            ("predictors", "registry: baseline, ro…, oracle"),
            ("experiments", "shots, rollouts, datasets, run_jobs"),
            ("metrics", "d_lin, d_ang, d_norm, coverage"),
        ),
    ),
    ("training", (("training", "models from datasets or bags, tuning, shipped model"),)),
    ("evaluation", (("evaluation", "the paper's protocol, summary.json, tables, plots"),)),
    (
        "the service core",
        (
            ("push_request", "request checks"),
            ("push_service", "what predictor_node does, without ROS"),
        ),
    ),
    (
        "the ROS edge\n(rclpy, *_msgs only here)",
        (
            ("ros", "nodes, conversions, recorder, player"),
            ("commands + cli", "pioneer-push subcommands"),
        ),
    ),
)

CORE_COLOUR = "#dce9f5"
ROS_COLOUR = "#f6dcc8"
EDGE = "#44546a"


def draw(path: Path) -> Path:
    band_h, gap, width = 0.78, 0.32, 12.0
    fig_h = len(LAYERS) * (band_h + gap) + 0.6
    fig, ax = plt.subplots(figsize=(width, fig_h))
    ax.set_xlim(0.0, width)
    ax.set_ylim(0.0, fig_h)
    ax.axis("off")
    left, title_w = 0.2, 2.5
    for i, (title, modules) in enumerate(LAYERS):
        y = 0.3 + i * (band_h + gap)
        ros = i == len(LAYERS) - 1
        colour = ROS_COLOUR if ros else CORE_COLOUR
        ax.add_patch(
            FancyBboxPatch(
                (left, y), width - 2 * left, band_h, boxstyle="round,pad=0.02,rounding_size=0.08",
                facecolor=colour, edgecolor=EDGE, linewidth=1.0,
            )
        )  # fmt: skip
        ax.text(left + 0.12, y + band_h / 2, title, va="center", ha="left", fontsize=9,
                style="italic", color=EDGE, wrap=True)  # fmt: skip
        x0 = left + title_w
        box_w = (width - x0 - left - 0.15 * len(modules)) / len(modules)
        for j, (name, what) in enumerate(modules):
            x = x0 + j * (box_w + 0.15)
            ax.add_patch(
                FancyBboxPatch(
                    (x, y + 0.1), box_w, band_h - 0.2,
                    boxstyle="round,pad=0.01,rounding_size=0.05",
                    facecolor="white", edgecolor=EDGE, linewidth=0.8,
                )
            )  # fmt: skip
            ax.text(x + box_w / 2, y + band_h / 2 + 0.12, name, ha="center", va="center",
                    fontsize=10, fontweight="bold", family="monospace")  # fmt: skip
            ax.text(x + box_w / 2, y + band_h / 2 - 0.15, what, ha="center", va="center",
                    fontsize=7.5, color="#333333")  # fmt: skip
        if i > 0:
            ax.add_patch(
                FancyArrowPatch(
                    (width / 2 + 1.2, y - 0.02), (width / 2 + 1.2, y - gap + 0.02),
                    arrowstyle="-|>", mutation_scale=12, color=EDGE, linewidth=1.0,
                )
            )  # fmt: skip
    ax.text(width / 2 + 1.35, 0.3 + band_h + gap / 2, "imports", fontsize=7, color=EDGE,
            va="center")  # fmt: skip
    title = "pioneer_push_predictor: layers (a module never imports from a band above its own)"
    ax.set_title(title, fontsize=11, color=EDGE)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


if __name__ == "__main__":
    print(draw(Path(__file__).resolve().parent / "architecture.png"))
