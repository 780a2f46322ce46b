"""Where RO's error on a cylinder comes from: the contact frame's normal against the push.

    PYTHONPATH=$PWD python scripts/curved_contact_check.py

A flat bumper touches a convex round surface where the surface's normal is opposed to the
bumper's own: straight ahead of the object's centre. The learned predictor's contact frame
is the feature near the link that its contact model scores highest (as in training), and on
a curved surface that can be a feature beside the true touch point, whose normal is turned
away from the push. This script pushes validation cylinders only (the training cylinder and
``val_cylinder``; no test object), predicts each push with the improved RO (``ro``, the
shipped model) and reports, per push, in the push's frame (x along the push, y to its
left): the object centre's offset from the link's centre, the angle of the chosen contact
frame's inward normal from the push direction, the true and the predicted displacement, and
the error. Writes ``table.md`` and ``summary.json`` under ``--out``; the summary splits the
error by the angle.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SHAPES = ("training_cylinder", "pioneer_push_predictor/data/validation_objects/val_cylinder.yaml")
#: Angle bands (degrees) of the summary.
BANDS = ((0.0, 5.0), (5.0, 12.0), (12.0, 90.0))


def main() -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import RunOptions, shape_pushes
    from pioneer_push_predictor.geometry import quat_rotate
    from pioneer_push_predictor.learning import load_model
    from pioneer_push_predictor.metrics import predicted_true_poses
    from pioneer_push_predictor.predictors import PredictorResources, PushQuery, build_predictor

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--contacts", type=int, default=3, help="contacts per link and shot")
    parser.add_argument("--shots", type=int, default=2, help="shots per shape (turned)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "curved_contact_check")
    args = parser.parse_args()
    model = load_model(shipped_model_path())
    ro = build_predictor("ro", PredictorResources(model=model))
    shapes = shape_pushes(model, SHAPES, args.contacts, args.seed, RunOptions(), "nominal",
                          args.shots)  # fmt: skip
    rows = []
    for sp in shapes:
        for p in sp.pushes:
            query = PushQuery(sp.shot.features, p.link, p.link_pose, p.action,
                              robot_pose=p.robot_start)  # fmt: skip
            pred = ro.predict(query, np.random.default_rng(p.seed))
            final = predicted_true_poses(pred, p.object_start)[0]
            along = quat_rotate(p.link_pose[3:], np.array([1.0, 0.0, 0.0]))[:2]
            along /= np.linalg.norm(along)
            left = np.array([-along[1], along[0]])
            axes = np.stack([along, left])
            # The contact frame's z axis is the outward normal; inward is the push's way.
            inward = -quat_rotate(pred.contact_frame[3:], np.array([0.0, 0.0, 1.0]))[:2]
            angle = float(np.degrees(np.arctan2(inward @ left, inward @ along)))
            true = axes @ (p.object_end[:2] - p.object_start[:2])
            predicted = axes @ (final[:2] - p.object_start[:2])
            rows.append({
                "shape": Path(sp.name).stem, "link": p.link.value,
                "action": [p.action.linear_x, float(np.degrees(p.action.angular_z)),
                           p.action.duration],
                "offset": float(left @ (p.object_start[:2] - p.link_pose[:2])),
                "normal_angle_deg": angle,
                "true": true.tolist(), "predicted": predicted.tolist(),
                "error": (predicted - true).tolist(),
                "model_set": pred.notes.get("model_set", ""),
            })  # fmt: skip
    bands = {}
    for lo, hi in BANDS:
        mine = [r for r in rows if lo <= abs(r["normal_angle_deg"]) < hi]
        err = np.array([r["error"] for r in mine]).reshape(-1, 2)
        bands[f"{lo:g}-{hi:g} deg"] = {
            "pushes": len(mine),
            "rms_along_m": float(np.sqrt(np.mean(err[:, 0] ** 2))) if len(mine) else None,
            "rms_left_m": float(np.sqrt(np.mean(err[:, 1] ** 2))) if len(mine) else None,
        }
    angle = np.array([r["normal_angle_deg"] for r in rows])
    offset = np.array([r["offset"] for r in rows])
    left_err = np.array([r["error"][1] for r in rows])
    summary = {
        "command": "PYTHONPATH=$PWD python scripts/curved_contact_check.py "
        f"--contacts {args.contacts} --shots {args.shots} --seed {args.seed}",
        "pushes": len(rows),
        "by_normal_angle": bands,
        "corr_angle_left_error": float(np.corrcoef(angle, left_err)[0, 1]),
        "corr_offset_angle": float(np.corrcoef(offset, angle)[0, 1]),
        "rows": rows,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n", "utf-8")
    lines = [f"`{summary['command']}`", "",
             "Push frame: x along the push, y to its left (m); angle: the contact frame's "
             "inward normal from the push direction.", "",
             "| shape | link | action (m/s, °/s, s) | offset | angle (°) | true (x, y) | "
             "predicted (x, y) | error (x, y) | set |", "|---" * 9 + "|"]  # fmt: skip
    for r in rows:
        v, w, t = r["action"]
        lines.append(
            f"| {r['shape']} | {r['link']} | {v:.2f}, {w:+.0f}, {t:.0f} | {r['offset']:+.3f} | "
            f"{r['normal_angle_deg']:+.1f} | {r['true'][0]:.3f}, {r['true'][1]:+.3f} | "
            f"{r['predicted'][0]:.3f}, {r['predicted'][1]:+.3f} | "
            f"{r['error'][0]:+.3f}, {r['error'][1]:+.3f} | {r['model_set']} |"
        )
    lines += ["", "| normal angle | pushes | RMS error along (m) | RMS error left (m) |",
              "|---|---|---|---|"]  # fmt: skip
    for band, b in bands.items():
        if b["pushes"]:
            lines.append(f"| {band} | {b['pushes']} | {b['rms_along_m']:.3f} | "
                         f"{b['rms_left_m']:.3f} |")  # fmt: skip
    lines += ["", f"Correlation of the angle with the leftward error: "
              f"{summary['corr_angle_left_error']:+.2f}; of the offset with the angle: "
              f"{summary['corr_offset_angle']:+.2f}."]  # fmt: skip
    (args.out / "table.md").write_text("\n".join(lines) + "\n", "utf-8")
    print("\n".join(lines[-len(bands) - 4 :]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
