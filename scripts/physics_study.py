"""Physics and hybrid predictors beside the others, in the nominal and perturbed worlds.

Runs the test protocol (``pioneer-push evaluate``'s, a small size: this is a shared 2-core
machine) once per world on the library's five test objects, ``examples/objects`` and (in
the perturbed world) ``examples/tall_objects``; writes ``summary.json`` and ``table.md``
per world under ``--out``, Fig. 3-style pictures of physics and hybrid predictions, and
``section.md``: the Markdown tables of RESULTS.md's physics section.

    PYTHONPATH=$PWD python scripts/physics_study.py --query-poses 2 --repeats 1 --workers 2
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LIBRARY = ("test_cube", "cuboid", "triangular_prism", "rounded_triangular_prism", "cylinder")
EXAMPLES = tuple(
    sorted(str(p.relative_to(ROOT)) for p in (ROOT / "examples/objects").glob("*.yaml"))
)
TALL = tuple(
    sorted(str(p.relative_to(ROOT)) for p in (ROOT / "examples/tall_objects").glob("*.yaml"))
)
PREDICTORS = (
    "baseline",
    "ro",
    "ro3oe",
    "physics",
    "physics_shot",
    "hybrid",
    "oracle",
    "noise_floor",
    # Last, so that the rows above keep the seeds of the runs before it (a predictor's
    # seed is its place in the list).
    "hybrid_members",
)
COLUMNS = (
    ("d_norm_mean", "d_norm", 3),
    ("d_lin_mean", "d_lin (m)", 3),
    ("d_ang_mean", "d_ang", 4),
    ("best_d_norm_mean", "best d_norm", 3),
    ("cover50", "cover50", 2),
    ("cover90", "cover90", 2),
    ("nll", "nll", 1),
    ("energy", "energy (m)", 3),
    ("cpu_seconds_mean", "CPU s / prediction", 2),
)


def _name(obj: str) -> str:
    return Path(obj).stem


def _group_rows(outcomes, names):
    from pioneer_push_predictor.evaluation import summary_rows

    return summary_rows(outcomes, names)


def _table(rows, objects, title) -> list[str]:
    """Per predictor: the mean over ``objects``' pushes (pooled outcomes)."""
    lines = [f"**{title}**", "", "| predictor | " + " | ".join(c[1] for c in COLUMNS) + " |"]
    lines.append("|---" * (len(COLUMNS) + 1) + "|")
    for r in rows:
        if r["object"] != "total":
            continue
        cells = []
        for key, _, digits in COLUMNS:
            v = r.get(key)
            cells.append("–" if v is None else f"{v:.{digits}f}")
        lines.append(f"| {r['predictor']} | " + " | ".join(cells) + " |")
    return lines + [""]


def _per_object(rows, objects) -> list[str]:
    preds = [p for p in PREDICTORS if any(r["predictor"] == p for r in rows)]
    lines = ["| object | " + " | ".join(preds) + " |", "|---" * (len(preds) + 1) + "|"]
    index = {(r["object"], r["predictor"]): r for r in rows}
    for obj in [*objects, "total"]:
        cells = []
        for p in preds:
            r = index.get((obj, p))
            cells.append("–" if r is None else f"{r['d_norm_mean']:.3f}")
        lines.append(f"| {obj} | " + " | ".join(cells) + " |")
    return lines + [""]


def pictures(objects, settings, out: Path, names=("physics", "hybrid")) -> list[str]:
    """The first front and side push of every object, for each of ``names``."""
    from pioneer_push_predictor.evaluation.plots import draw_push
    from pioneer_push_predictor.evaluation.protocol import (
        predict_job,
        prediction_groups,
        prediction_jobs,
    )
    from pioneer_push_predictor.evaluation.push_outcome import PushOutcome
    from pioneer_push_predictor.learning import BaselinePredictor
    from pioneer_push_predictor.metrics import predicted_true_poses
    from pioneer_push_predictor.sim import load_object

    out.mkdir(parents=True, exist_ok=True)
    jobs = {
        (j.obj, j.members[0][0], j.predictor): j
        for j in prediction_jobs(objects, settings, settings.models)
        if j.predictor in names
    }
    written = []
    for op, src in zip(objects, settings.objects, strict=True):
        outline = load_object(src).outline()
        groups = prediction_groups(op.pushes, settings.share_repeats)
        picked = [next(g for g in groups if g[0][1].link.value == lk) for lk in ("front", "side")]
        for members in picked:
            pi, push = members[0]
            for name in names:
                pred = predict_job(jobs[(op.name, pi, name)])
                base = BaselinePredictor().predict(
                    push.action, link=push.link, link_pose=push.link_pose,
                    true_object_pose=push.object_start,
                )  # fmt: skip
                outcome = PushOutcome(
                    object=op.name, action="straight" if abs(push.action.angular_z) < 1e-9
                    else "turn", link=push.link.value, friction=float(push.friction),
                    initial=push.object_start.tolist(), truth=push.object_end.tolist(),
                    predictions=predicted_true_poses(pred, push.object_start).tolist(),
                    log_likelihoods=pred.log_likelihoods.tolist(),
                    baseline=predicted_true_poses(base, push.object_start)[0].tolist(),
                    link_pose=push.link_pose.tolist(), robot_pose=push.robot_start.tolist(),
                    features_xy=op.shot.features.positions[::4, :2].tolist(),
                    compute_time=pred.compute_time,
                )  # fmt: skip
                outcome = outcome.scored()
                path = out / f"{settings.world}_{op.name}_{push.link.value}_{name}.png"
                draw_push(outcome, outline, path)
                written.append(os.path.relpath(path, ROOT))
    return written


def run_world(world: str, args, out: Path) -> tuple[dict, list[str]]:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.evaluation import EvaluationSettings, evaluate, write_summary
    from pioneer_push_predictor.evaluation.protocol import protocol_dict
    from pioneer_push_predictor.experiments import RunOptions

    groups = {"library": LIBRARY, "examples": EXAMPLES}
    if world == "perturbed":
        groups["tall"] = TALL
    objects = tuple(o for g in groups.values() for o in g)
    settings = EvaluationSettings(
        objects=objects, predictors=tuple(args.predictors.split(",")),
        query_poses=args.query_poses,
        repeats=args.repeats, seed=args.seed, models=(str(shipped_model_path()),), world=world,
    )  # fmt: skip
    t0 = time.time()
    pushed, outcomes = evaluate(settings, RunOptions(workers=args.workers, progress=True))
    minutes = (time.time() - t0) / 60.0
    names = [o.name for o in pushed]
    result = {"world": world, "minutes": minutes, "groups": {}}
    for group, objs in groups.items():
        keep = {_name(o) for o in objs}
        rows = _group_rows([o for o in outcomes if o.obj in keep], [n for n in names if n in keep])
        result["groups"][group] = rows
    all_rows = _group_rows(outcomes, names)
    protocol = protocol_dict(settings) | {
        "pushes_per_object": {o.name: len(o.pushes) for o in pushed},
        "command": "python scripts/physics_study.py " + " ".join(sys.argv[1:]),
        "minutes": minutes,
    }
    (out / world).mkdir(parents=True, exist_ok=True)
    write_summary(out / world / "summary.json", all_rows, protocol)
    result["protocol"] = {"query_poses": args.query_poses, "repeats": args.repeats,
                          "seed": args.seed}  # fmt: skip
    (out / world / "groups.json").write_text(json.dumps(result, indent=1), encoding="utf-8")
    pics = pictures(pushed, settings, out / "pictures") if args.pictures else []
    return result, pics


def section(results: list[dict], pics: list[str], args) -> str:
    lines = [
        "Command: `PYTHONPATH=$PWD python scripts/physics_study.py "
        f"--query-poses {args.query_poses} --repeats {args.repeats} --workers {args.workers}` "
        f"(seed {args.seed}, shipped model, predictor budget `default`).",
        "",
    ]
    for res in results:
        p = res.get("protocol", {})
        lines.append(
            f"### {res['world']} world ({res['minutes']:.0f} min; query poses "
            f"{p.get('query_poses', '?')} per link and object, {p.get('repeats', '?')} repeat)"
        )
        lines.append("")
        for group, rows in res["groups"].items():
            objs = sorted({r["object"] for r in rows} - {"total"})
            lines += _table(rows, objs, f"{group} ({', '.join(objs)})")
            lines += _per_object(rows, objs)
    lines.append(
        "Pictures (Fig. 3 style: true final pose green, predictions red/orange, baseline dashed):"
    )
    lines.append("")
    lines += [f"![{Path(p).stem}]({p})" for p in pics]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--query-poses", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--worlds", nargs="+", default=["nominal", "perturbed"])
    parser.add_argument("--no-pictures", dest="pictures", action="store_false")
    parser.add_argument(
        "--predictors", default=",".join(PREDICTORS), help="comma-separated predictor names"
    )
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "physics")
    args = parser.parse_args(argv)
    for world in args.worlds:
        run_world(world, args, args.out)
        # The section covers every world run into --out so far (a world may be rerun alone).
        results = [
            json.loads((args.out / w / "groups.json").read_text(encoding="utf-8"))
            for w in ("nominal", "perturbed")
            if (args.out / w / "groups.json").exists()
        ]
        pics = sorted(os.path.relpath(p, ROOT) for p in (args.out / "pictures").glob("*.png"))
        (args.out / "section.md").write_text(section(results, pics, args), encoding="utf-8")
    print((args.out / "section.md").read_text(encoding="utf-8"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
