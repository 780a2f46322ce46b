"""How close the physics predictor's reconstruction comes to the true shape, on validation shapes.

For every validation shape (the training cube and cylinder, the package's validation shapes,
``examples/validation_objects``; no test object unless ``--shapes`` names them), in the
nominal and the perturbed world, ``--shots`` shots with the object turned between them (as
``experiments.shape_pushes`` takes them): the reconstruction from the features alone (what
the predictor node has, as the ``physics`` predictor runs it) against the true footprint
and height. Per shape and world: the completion kinds, the footprint's intersection over
union with the truth, its area and centroid errors, and the height error (a completion
marked "round" is simulated as a cylinder). Writes ``summary.json`` and ``table.md`` under
``--out``.

    PYTHONPATH=$PWD python scripts/reconstruction_check.py --shots 4
"""

from __future__ import annotations

import argparse
import json
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np
from matplotlib.path import Path as PolygonPath
from validation_shapes import validation_shapes

ROOT = Path(__file__).resolve().parent.parent
CELL = 0.002  # raster cell of the IoU (m)


def _world_outline(spec, pose) -> np.ndarray:
    from pioneer_push_predictor.geometry import yaw_from_quat

    yaw = float(yaw_from_quat(pose[3:]))
    c, s = np.cos(yaw), np.sin(yaw)
    return spec.outline() @ np.array([[c, s], [-s, c]]) + pose[:2]


def iou(a: np.ndarray, b: np.ndarray) -> float:
    """Intersection over union of two polygons ``(M, 2)``, rasterised on :data:`CELL`."""
    lo = np.minimum(a.min(axis=0), b.min(axis=0)) - CELL
    hi = np.maximum(a.max(axis=0), b.max(axis=0)) + CELL
    xs = np.arange(lo[0], hi[0], CELL)
    ys = np.arange(lo[1], hi[1], CELL)
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    ina = PolygonPath(a).contains_points(grid)
    inb = PolygonPath(b).contains_points(grid)
    union = np.count_nonzero(ina | inb)
    return float(np.count_nonzero(ina & inb) / union) if union else 0.0


def main() -> int:
    from pioneer_push_predictor.experiments import (
        object_pose_on_ground,
        take_shot,
    )
    from pioneer_push_predictor.experiments.shapes import SHAPE_HEADING, SHAPE_POSE
    from pioneer_push_predictor.geometry import quat_to_matrix
    from pioneer_push_predictor.reconstruction import ReconstructionError, reconstruct
    from pioneer_push_predictor.reconstruction.shape import area_centroid
    from pioneer_push_predictor.sim import World, load_object
    from pioneer_push_predictor.sim.objects import signed_area

    default_shapes = validation_shapes()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shots", type=int, default=4, help="shots per shape and world")
    parser.add_argument("--shapes", help="comma-separated objects (default: validation shapes)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "reconstruction_check")
    args = parser.parse_args()
    shapes = args.shapes.split(",") if args.shapes else list(default_shapes)

    rows = []
    for w, world_name in enumerate(("nominal", "perturbed")):
        for i, name in enumerate(shapes):
            spec = load_object(name)
            world = World(spec, world=world_name)
            gen = np.random.default_rng([args.seed + w, 23, i])
            x, y, yaw = SHAPE_POSE
            for k in range(args.shots):
                turned = yaw + 2.0 * np.pi * k / args.shots
                shot = take_shot(
                    world, object_pose_on_ground(world, x, y, turned), SHAPE_HEADING, gen
                )
                f = shot.features
                normals = quat_to_matrix(f.poses[:, 3:])[:, :, 2]
                truth = _world_outline(spec, shot.object_pose)
                row = {"shape": spec.name, "world": world_name, "shot": k}
                try:
                    rec = reconstruct(f.positions, normals)
                except ReconstructionError as err:
                    rows.append({**row, "completion": "refused", "reason": str(err)})
                    continue
                true_area = abs(signed_area(truth))
                rows.append({
                    **row,
                    "completion": rec.completion.value + (" round" if rec.radius else ""),
                    "iou": iou(rec.footprint, truth),
                    "area_ratio": rec.area / true_area,
                    "centroid_error": float(np.linalg.norm(rec.centroid - area_centroid(truth))),
                    "height_error": rec.height - spec.height,
                })  # fmt: skip
    groups = defaultdict(list)
    for r in rows:
        groups[(r["world"], r["shape"])].append(r)
        groups[(r["world"], "total")].append(r)
    table = [
        "| world | shape | completions | IoU | area ratio | centroid error (cm) "
        "| height error (cm) |",
        "|---|---|---|---|---|---|---|",
    ]
    summary = {}
    for (world_name, shape), v in groups.items():
        ok = [r for r in v if r["completion"] != "refused"]
        kinds = Counter(r["completion"] for r in v)
        entry = {
            "shots": len(v),
            "completions": dict(kinds),
            "iou": float(np.mean([r["iou"] for r in ok])) if ok else None,
            "area_ratio": float(np.mean([r["area_ratio"] for r in ok])) if ok else None,
            "centroid_error": float(np.mean([r["centroid_error"] for r in ok])) if ok else None,
            "height_error": float(np.mean([r["height_error"] for r in ok])) if ok else None,
        }
        summary[f"{world_name}/{shape}"] = entry
        if ok:
            table.append(
                f"| {world_name} | {shape} | "
                + ", ".join(f"{k} {n}" for k, n in sorted(kinds.items()))
                + f" | {entry['iou']:.2f} | {entry['area_ratio']:.2f} | "
                f"{100 * entry['centroid_error']:.1f} | {100 * entry['height_error']:+.1f} |"
            )
    args.out.mkdir(parents=True, exist_ok=True)
    command = "PYTHONPATH=$PWD python scripts/reconstruction_check.py " + (
        f"--shots {args.shots} --seed {args.seed}"
        + (f" --shapes {args.shapes}" if args.shapes else "")
    )
    (args.out / "summary.json").write_text(
        json.dumps({"command": command, "groups": summary, "shots": rows}, indent=2) + "\n",
        "utf-8",
    )
    (args.out / "table.md").write_text(f"`{command}`\n\n" + "\n".join(table) + "\n", "utf-8")
    print("\n".join(table))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
