"""How round, and how rectangular, each validation shape's reconstructed footprint is: the
tests that make a reconstruction a cylinder or a box.

For every validation shape (the training cube and cylinder, the package's validation
shapes, ``examples/validation_objects``; ``--shapes`` names others), in the nominal and the
perturbed world, ``--shots`` shots with the object turned between them (as
``experiments.shape_pushes`` takes them): the completion, and for a footprint read from a
seen top the circle fitted to its outline — its radius, the RMS radial residual relative
to it, and the residual's parts the round test bounds
(``reconstruction.shape.roundness``; ``ReconstructionSettings.round_ellipse``,
``round_residual``, ``round_max_residual``): harmonic 2 (an elongation), harmonics 3–12
(corners), the largest residual left without harmonics 0–2 — and the share of its
smallest bounding rectangle it fills (``box_fill``). Prints one line per shot and writes
``table.md`` under ``--out``.

    PYTHONPATH=$PWD python scripts/round_check.py --shots 4
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np
from validation_shapes import validation_shapes

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    from pioneer_push_predictor.experiments import (
        object_pose_on_ground,
        take_shot,
    )
    from pioneer_push_predictor.experiments.shapes import SHAPE_HEADING, SHAPE_POSE
    from pioneer_push_predictor.geometry import quat_to_matrix
    from pioneer_push_predictor.reconstruction import (
        Completion,
        ReconstructionError,
        ReconstructionSettings,
        reconstruct,
    )
    from pioneer_push_predictor.reconstruction.shape import (
        min_area_rectangle,
        outline_circle,
        regular_fit,
        roundness,
    )
    from pioneer_push_predictor.sim import World, load_object

    default_shapes = validation_shapes()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shots", type=int, default=4, help="shots per shape and world")
    parser.add_argument("--shapes", help="comma-separated objects (default: validation shapes)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "round_check")
    args = parser.parse_args()
    shapes = args.shapes.split(",") if args.shapes else list(default_shapes)
    s = ReconstructionSettings()
    never_round = replace(s, round_residual=0.0, box_fill=2.0, regular_residual=0.0)
    lines = [
        "| world | shape | shot | completion | round | radius (cm) | RMS / radius "
        "| harmonic 2 / radius | harmonics 3-12 / radius | max left (mm) | rectangle fill "
        "| regular n-gon: n, RMS / radius, RMS / circle's | footprint |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for w, world_name in enumerate(("nominal", "perturbed")):
        for i, name in enumerate(shapes):
            spec = load_object(name)
            world = World(spec, world=world_name)
            gen = np.random.default_rng([args.seed + w, 23, i])
            x, y, yaw = SHAPE_POSE
            for k in range(args.shots):
                turned = yaw + 2.0 * np.pi * k / args.shots
                pose = object_pose_on_ground(world, x, y, turned)
                f = take_shot(world, pose, SHAPE_HEADING, gen).features
                try:
                    rec = reconstruct(f.positions, quat_to_matrix(f.poses[:, 3:])[:, :, 2])
                except ReconstructionError as err:
                    lines.append(f"| {world_name} | {spec.name} | {k} | refused: {err} |")
                    continue
                cells = f"| {world_name} | {spec.name} | {k} | {rec.completion.value} | "
                cells += "yes" if rec.radius is not None else "no"
                if rec.completion is Completion.TOP:
                    # The fit on the footprint as traced (a round one becomes a ring).
                    normals = quat_to_matrix(f.poses[:, 3:])[:, :, 2]
                    traced = reconstruct(f.positions, normals, settings=never_round)
                    fit = outline_circle(traced.footprint, s.round_sample)
                    m = roundness(traced.footprint, s.round_sample, s.round_harmonics)
                    if fit is None or m is None:
                        lines.append(cells + " | degenerate | | | | | | |")
                        continue
                    _, r, res = fit
                    rms = float(np.sqrt(np.mean(res**2)))
                    _, size, _ = min_area_rectangle(traced.footprint)
                    fill = traced.area / float(np.prod(size))
                    cells += f" | {100 * r:.1f} | {rms / r:.3f} | {m.ellipse:.3f} | "
                    cells += f"{m.polygon:.3f} | {1000 * m.max_residual:.1f} | {fill:.3f} | "
                    reg = regular_fit(traced.footprint, s.round_sample, s.regular_sides)
                    if reg is not None:
                        cells += f"{reg.sides}, {reg.rms / reg.radius:.3f}, "
                        cells += f"{reg.rms / max(reg.circle_rms, 1e-12):.2f}"
                    kind = "circle" if rec.radius is not None else f"{len(rec.footprint)}-gon"
                    cells += f" | {kind} |"
                else:
                    cells += " | | | | | | | | |"
                lines.append(cells)
                print(cells, flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    command = "PYTHONPATH=$PWD python scripts/round_check.py " + (
        f"--shots {args.shots} --seed {args.seed}"
        + (f" --shapes {args.shapes}" if args.shapes else "")
    )
    (args.out / "table.md").write_text(f"`{command}`\n\n" + "\n".join(lines) + "\n", "utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
