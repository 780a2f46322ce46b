"""The study: Table I and Fig. 4 in the MuJoCo world, flat + curved, calibration.

``make study`` (= ``python scripts/study.py --workers 2``) regenerates everything from
scratch, reusing what already exists under ``build/``:

1. datasets (seeded): the paper's training set on the training cube
   (``build/datasets/training_set.npz``, seed 0, as ``make model``) and the same plan on the
   ``training_cylinder`` (``build/datasets/training_cylinder_set.npz``, seed 0);
2. models (``build/study/models/``): the cube's 100/200/500-push models (the 500 one equals
   the shipped model) and the cylinder's 500-push model, as ``pioneer-push train --data …
   --max-pushes N --seed 0`` (no tuning: the shipped model's tuning kept the starting
   bandwidths, ``data/models/default.tuning.json``);
3. the full protocol (paper §V) on the five simulated test objects: baseline,
   oracle, RO/RO+3OE/RO+5OE × 100/200/500 and the flat + curved rows (``ro_fc``,
   ``ro3oe_fc``: 500-push cube + cylinder models);
4. the real-robot rows in simulation: large and small box, straight pushes only, 20 pushes
   each (40 in all, the paper's count), the test shots' depth noise × ``--noise-scale``;
5. ``results/study/``: ``summary.json`` (``rows`` and ``protocol`` of the
   simulated protocol; ``real_robot_sim`` with its own rows and protocol), ``table.md``,
   Fig. 4 plots, Fig. 3-style push pictures; and the generated part of ``RESULTS.md``.

``--report-only`` rewrites the generated part of ``RESULTS.md`` from ``summary.json``.
``RESULTS.md`` keeps everything outside the ``<!-- BEGIN GENERATED -->`` / ``<!-- END
GENERATED -->`` markers (the hand-written discussion) untouched.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pioneer_push_predictor import cli  # noqa: E402
from pioneer_push_predictor.commands.run_options import add_run_arguments, run_options  # noqa: E402
from pioneer_push_predictor.experiments import RunOptions  # noqa: E402
from pioneer_push_predictor.predictors import predictor_names, predictor_spec  # noqa: E402

BEGIN = "<!-- BEGIN GENERATED (scripts/study.py --report-only rewrites this part) -->"
END = "<!-- END GENERATED -->"
SIZES = (100, 200, 500)
REAL_OBJECTS = ("large_box", "small_box")
#: Depth-noise multiplier of the real-robot rows (see RESULTS.md, "real-robot rows").
REAL_NOISE_SCALE = 2.5

#: The paper's Table I (500 training pushes), mean ± std of d_norm; our object names.
_PAPER_ROWS = {  # object: baseline, RO, RO+3OE, RO+5OE
    "cuboid": ((0.185, 0.126), (0.035, 0.041), (0.036, 0.035), (0.036, 0.036)),
    "test_cube": ((0.176, 0.127), (0.059, 0.081), (0.052, 0.067), (0.052, 0.067)),
    "rounded_triangular_prism": ((0.196, 0.141), (0.057, 0.075), (0.059, 0.068),
                                 (0.061, 0.071)),
    "triangular_prism": ((0.254, 0.130), (0.153, 0.086), (0.124, 0.095), (0.129, 0.097)),
    "cylinder": ((0.219, 0.111), (0.129, 0.068), (0.149, 0.111), (0.160, 0.119)),
    "total": ((0.206, 0.131), (0.087, 0.085), (0.084, 0.091), (0.088, 0.096)),
    "large_box": ((0.213, 0.098), (0.127, 0.027), (0.161, 0.053), (0.163, 0.054)),
    "small_box": ((0.276, 0.077), (0.064, 0.054), (0.113, 0.071), (0.106, 0.076)),
    "total_real": ((0.244, 0.093), (0.096, 0.052), (0.137, 0.066), (0.135, 0.072)),
}  # fmt: skip
PAPER_TABLE = {
    obj: dict(zip(("baseline", "ro_paper", "ro3oe_paper", "ro5oe_paper"), row, strict=True))
    for obj, row in _PAPER_ROWS.items()
}
#: The paper's RO+3OE at 500 pushes in components (§V-F): 6.171 cm, 0.031.
PAPER_RO3OE_COMPONENTS = (0.06171, 0.031)
#: Every predictor the study runs, in table order.
STUDY_PREDICTORS = (
    "baseline", "ro_paper", "ro3oe_paper", "ro5oe_paper", "oracle", "ro_fc", "ro3oe_fc",
    "ro", "ro3oe", "ro5oe", "physics",
)  # fmt: skip
#: The paper's predictors, run with every training-set size (the others with 500 only).
PAPER_PREDICTORS = ("ro_paper", "ro3oe_paper", "ro5oe_paper")
#: Predictors with a column of the paper's numbers beside ours.
WITH_PAPER = ("baseline", *PAPER_PREDICTORS)
LABELS = {name: predictor_spec(name).label for name in predictor_names()}
ORDER = tuple(p for p in predictor_names() if p in STUDY_PREDICTORS)


def _log(msg: str) -> None:
    print(f"[study {time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


# ------------------------------------------------------------------ datasets and models


def make_datasets(data_dir: Path, options: RunOptions) -> dict[str, Path]:
    from pioneer_push_predictor.experiments import (
        CURVED_TRAINING_PLAN,
        TRAINING_PLAN,
        make_push_set,
        push_set_is_current,
        save_push_set,
    )

    plans = {
        "cube": (data_dir / "training_set.npz", TRAINING_PLAN),
        "cylinder": (data_dir / "training_cylinder_set.npz", CURVED_TRAINING_PLAN),
    }
    out = {}
    for name, (path, plan) in plans.items():
        if not push_set_is_current(path, plan, 0):
            _log(f"making {path} ({plan.obj}, seed 0)")
            save_push_set(make_push_set(plan, 0, options), path, plan, 0)
        out[name] = path
    return out


def make_models(datasets: dict[str, Path], model_dir: Path) -> dict[str, Path]:
    """The cube's 100- and 200-push models with the shipped model's tuning, the shipped
    model itself as the 500-push one, and the cylinder's 500-push model (flat + curved)."""
    from pioneer_push_predictor.config import shipped_model_path

    shipped = shipped_model_path()
    runs = {f"cube_{n}": (datasets["cube"], n) for n in SIZES if n != 500}
    runs["cylinder_500"] = (datasets["cylinder"], 500)
    out = {"cube_500": shipped}
    for name, (data, n) in runs.items():
        path = model_dir / f"{name}.npz"
        if not path.exists() or path.stat().st_mtime < data.stat().st_mtime:
            _log(f"training {path}")
            argv = ["train", "--data", str(data), "--max-pushes", str(n), "--seed", "0",
                    "--tuning-from", str(shipped), "--out", str(path)]  # fmt: skip
            if cli.main(argv) != 0:
                msg = f"training {name} failed"
                raise SystemExit(msg)
        out[name] = path
    return out


# ------------------------------------------------------------------ evaluation


def run_protocol(
    settings, options: RunOptions, out: Path, command: str
) -> tuple[dict, list, list]:
    from pioneer_push_predictor.evaluation import (
        evaluate,
        summary_rows,
        write_plots,
        write_summary,
        write_table,
    )

    t0 = time.perf_counter()
    objects, outcomes = evaluate(settings, options)
    names = [o.name for o in objects]
    protocol = asdict(settings) | {
        "pushes_per_object": {o.name: len(o.pushes) for o in objects},
        "command": command,
        "wall_seconds": round(time.perf_counter() - t0, 1),
        "workers": options.workers,
        "backend": options.backend.value,
    }
    rows = summary_rows(outcomes, names)
    out.mkdir(parents=True, exist_ok=True)
    write_summary(out / "summary.json", rows, protocol)
    write_table(out / "table.md", rows, names, protocol)
    write_plots(out, rows, names)
    return {"rows": rows, "protocol": protocol}, objects, outcomes


def draw_pictures(objects, settings, out: Path, count: int = 1) -> list[str]:
    """Fig. 3-style pictures: the first ``count`` front and side pushes of every object,
    RO+3OE (last model) predictions (same seeds as in the evaluation), and for the
    cylinder also the flat + curved RO+3OE."""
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
    written = []
    wanted = ["ro3oe"] + [p for p in ("ro3oe_fc",) if p in settings.predictors]
    model_path = settings.models[-1]
    jobs = {
        (j.obj, j.members[0][0], j.predictor): j
        for j in prediction_jobs(objects, settings, settings.models)
        if j.predictor in wanted and j.model_path == model_path
    }
    for op in objects:
        outline = load_object(op.name).outline()
        groups = prediction_groups(op.pushes, settings.share_repeats)
        picked = []
        for link in ("front", "side"):
            picked += [g for g in groups if g[0][1].link.value == link][:count]
        for members in picked:
            pi, push = members[0]
            for predictor in wanted:
                if predictor == "ro3oe_fc" and op.name != "cylinder":
                    continue
                pred = predict_job(jobs[(op.name, pi, predictor)])
                base = BaselinePredictor().predict(
                    push.action, link=push.link, link_pose=push.link_pose,
                    true_object_pose=push.object_start,
                )  # fmt: skip
                wz = push.action.angular_z
                action = "straight" if abs(wz) < 1e-9 else ("left" if wz > 0 else "right")
                outcome = PushOutcome(
                    object=op.name,
                    action=action,
                    link=push.link.value,
                    friction=float(push.friction),
                    initial=push.object_start.tolist(),
                    truth=push.object_end.tolist(),
                    predictions=predicted_true_poses(pred, push.object_start).tolist(),
                    log_likelihoods=pred.log_likelihoods.tolist(),
                    baseline=predicted_true_poses(base, push.object_start)[0].tolist(),
                    link_pose=push.link_pose.tolist(),
                    robot_pose=push.robot_start.tolist(),
                    features_xy=op.shot.features.positions[::4, :2].tolist(),
                    compute_time=pred.compute_time,
                )
                outcome = outcome.scored()
                name = f"{op.name}_{push.link.value}_{action}_{predictor}.png"
                draw_push(outcome, outline, out / name)
                written.append(os.path.relpath(out / name, ROOT))
    return written


# ------------------------------------------------------------------ RESULTS.md


def _t(predictor: str, top: int) -> int:
    """The training size a predictor's rows carry (0 for predictors without a model)."""
    from pioneer_push_predictor.predictors import Needs

    return top if Needs.MODEL in predictor_spec(predictor).needs else 0


def _index(rows):
    return {(r["object"], r["predictor"], r["train_pushes"]): r for r in rows}


def _cell(r, key="d_norm_mean", std="d_norm_std", digits=3) -> str:
    if r is None or r.get(key) is None:
        return "–"
    if std is None:
        return f"{r[key]:.{digits}f}"
    return f"{r[key]:.{digits}f} ± {r[std]:.{digits}f}"


def _paper(obj: str, predictor: str) -> str:
    v = PAPER_TABLE.get(obj, {}).get(predictor)
    return f"{v[0]:.3f} ± {v[1]:.3f}" if v else "–"


def _table_i(rows, objects, top, total_key="total") -> list[str]:
    """Table I: ours beside the paper's, d_norm mean ± std, 500 training pushes."""
    idx = _index(rows)
    preds = [p for p in ORDER if any(r["predictor"] == p for r in rows)]
    head = ["Object"]
    for p in preds:
        head.append(LABELS[p])
        if p in WITH_PAPER:
            head.append(f"{LABELS[p].removesuffix(' (paper)')}: the paper's number")
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    for obj in [*objects, "total"]:
        cells = [f"*{obj.capitalize()}*" if obj == "total" else obj]
        for p in preds:
            cells.append(_cell(idx.get((obj, p, _t(p, top)))))
            if p in WITH_PAPER:
                cells.append(_paper(total_key if obj == "total" else obj, p))
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _component_table(rows, objects, top) -> list[str]:
    idx = _index(rows)
    preds = [p for p in ORDER if any(r["predictor"] == p for r in rows)]
    head = ["Object"] + [LABELS[p] for p in preds]
    lines = [
        "| " + " | ".join(head) + " |",
        "|---" * len(head) + "|",
    ]
    for obj in [*objects, "total"]:
        cells = [f"*{obj.capitalize()}*" if obj == "total" else obj]
        for p in preds:
            r = idx.get((obj, p, _t(p, top)))
            if r is None or r.get("d_lin_mean") is None:
                cells.append("–")
            else:
                cells.append(f"{100 * r['d_lin_mean']:.1f} cm / {r['d_ang_mean']:.3f}")
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _ratio_table(rows, top) -> list[str]:
    idx = _index(rows)
    base = idx.get(("total", "baseline", 0))
    oracle = idx.get(("total", "oracle", 0))
    lines = [
        "| Predictor | training pushes | total d_norm | ÷ baseline | ÷ oracle "
        "| paper ÷ baseline |",
        "|---|---|---|---|---|---|",
    ]
    for p in ORDER:
        sizes = sorted({r["train_pushes"] for r in rows if r["predictor"] == p})
        for t in sizes:
            r = idx.get(("total", p, t))
            if r is None or r.get("d_norm_mean") is None:
                continue
            rb = r["d_norm_mean"] / base["d_norm_mean"] if base else float("nan")
            ro = r["d_norm_mean"] / oracle["d_norm_mean"] if oracle else float("nan")
            paper = PAPER_TABLE["total"].get(p) if t in (0, 500) else None
            pr = f"{paper[0] / PAPER_TABLE['total']['baseline'][0]:.2f}" if paper else "–"
            lines.append(
                f"| {LABELS[p]} | {t or '–'} | {r['d_norm_mean']:.3f} | {rb:.2f} | {ro:.0f}× "
                f"| {pr} |"
            )
    return lines


def _size_table(rows, objects) -> list[str]:
    idx = _index(rows)
    lines = ["| Predictor | " + " | ".join(str(s) for s in SIZES) + " |",
             "|---" * (len(SIZES) + 1) + "|"]  # fmt: skip
    for p in PAPER_PREDICTORS:
        cells = [_cell(idx.get(("total", p, s))) for s in SIZES]
        lines.append(f"| {LABELS[p]} | " + " | ".join(cells) + " |")
    return lines


def _calibration_table(rows, objects, top) -> list[str]:
    idx = _index(rows)
    preds = [p for p in ORDER if any(r["predictor"] == p for r in rows)]
    lines = [
        "| Predictor | inside (position & yaw) | position | yaw | spread radius | "
        + " | ".join(f"{o} inside" for o in objects)
        + " |",
        "|---" * (5 + len(objects)) + "|",
    ]
    for p in preds:
        t = _t(p, top)
        r = idx.get(("total", p, t))
        if r is None or r.get("cover") is None:
            continue
        per = [idx.get((o, p, t)) for o in objects]
        per_cells = [f"{100 * q['cover']:.0f} %" if q and q.get("cover") is not None else "–"
                     for q in per]  # fmt: skip
        lines.append(
            f"| {LABELS[p]} | {100 * r['cover']:.1f} % | {100 * r['cover_position']:.1f} % | "
            f"{100 * r['cover_yaw']:.1f} % | {100 * r['spread_mean']:.1f} cm | "
            + " | ".join(per_cells)
            + " |"
        )
    return lines


def _density_table(rows, objects, top) -> list[str]:
    """The predictive density's scores: cover50/cover90, median NLL, energy score."""
    idx = _index(rows)
    preds = [p for p in ORDER if any(r["predictor"] == p for r in rows)]
    lines = [
        "| Predictor | cover50 | cover90 | NLL (median) | energy (cm) | "
        + " | ".join(f"{o} cover90" for o in objects) + " |",
        "|---" * (5 + len(objects)) + "|",
    ]  # fmt: skip
    for p in preds:
        t = _t(p, top)
        r = idx.get(("total", p, t))
        if r is None or r.get("cover90") is None:
            continue
        per = [idx.get((o, p, t)) for o in objects]
        per_cells = [f"{q['cover90']:.2f}" if q and q.get("cover90") is not None else "–"
                     for q in per]  # fmt: skip
        lines.append(
            f"| {LABELS[p]} | {r['cover50']:.2f} | {r['cover90']:.2f} | {r['nll_median']:.1f} "
            f"| {100 * r['energy']:.1f} | " + " | ".join(per_cells) + " |"
        )
    return lines


def generated_section(summary: dict) -> str:
    from pioneer_push_predictor.metrics import COVER_DISTANCE, COVER_YAW

    rows, proto = summary["rows"], summary["protocol"]
    objects = [o for o in proto["objects"]]
    top = max(r["train_pushes"] for r in rows)
    n_pushes = sum(proto["pushes_per_object"].values())
    idx = _index(rows)
    real = summary.get("real_robot_sim")
    out = [
        BEGIN,
        "",
        f"Generated by `{summary['command']}` from `results/study/summary.json`"
        f" ({summary['finished']}, {summary['wall_minutes']:.1f} min on {summary['machine']}).",
        "",
        f"**Protocol** — {'FULL paper protocol' if summary['full_protocol'] else 'REDUCED run'}:"
        f" {len(objects)} objects, {proto['query_poses']} query poses per link and object,"
        f" {proto['repeats']} repeats per action → {n_pushes} test pushes"
        f" ({', '.join(f'{k} {v}' for k, v in proto['pushes_per_object'].items())});"
        f" predictor budget `{proto['budget']}`; seed {proto['seed']};"
        f" share repeats: {proto['share_repeats']} (one prediction per query pose and action,"
        " scored on all its repeats); models trained on"
        f" {', '.join(str(s) for s in SIZES)} pushes of the cube + 500 of the cylinder"
        " (flat + curved rows).",
        "",
        f"## Table I — average normalised error d_norm, {top} training pushes",
        "",
        "Mean ± std over every kept prediction of every push (the paper's statistic);"
        " paper's numbers beside ours.",
        "",
        *_table_i(rows, objects, top),
        "",
        "Over the single likeliest prediction per push (`best_d_norm_mean`):",
        "",
    ]
    preds = [p for p in ORDER if any(r["predictor"] == p for r in rows)]
    out += ["| Object | " + " | ".join(LABELS[p] for p in preds) + " |",
            "|---" * (len(preds) + 1) + "|"]  # fmt: skip
    for obj in [*objects, "total"]:
        cells = [
            _cell(
                idx.get((obj, p, _t(p, top))),
                "best_d_norm_mean",
                "best_d_norm_std",
            )
            for p in preds
        ]
        out.append(f"| {obj} | " + " | ".join(cells) + " |")
    out += [
        "",
        "## Linear and angular error (d_lin / d_ang), " + f"{top} training pushes",
        "",
        f"Paper, RO+3OE total: {100 * PAPER_RO3OE_COMPONENTS[0]:.1f} cm /"
        f" {PAPER_RO3OE_COMPONENTS[1]:.3f}.",
        "",
        *_component_table(rows, objects, top),
        "",
        "## Ratios to the baseline and to the oracle (total d_norm)",
        "",
        *_ratio_table(rows, top),
        "",
        "## Training-set size (Fig. 4, left): total d_norm",
        "",
        *_size_table(rows, objects),
        "",
        f"![Fig. 4 left]({summary['plots']['by_train_pushes']})",
        f"![Fig. 4 right]({summary['plots']['by_object']})",
        "",
        "## Flat + curved",
        "",
    ]
    fc = [p for p in ("ro_fc", "ro3oe_fc") if any(r["predictor"] == p for r in rows)]
    if fc:
        out += ["| Object | " + " | ".join(
            f"{LABELS[p]} | {LABELS[p.replace('_fc', '_paper')]} | curved model used"
            for p in fc) + " |",
            "|---" * (3 * len(fc) + 1) + "|"]  # fmt: skip
        for obj in [*objects, "total"]:
            cells = []
            for p in fc:
                r = idx.get((obj, p, top))
                cells += [
                    _cell(r),
                    _cell(idx.get((obj, p.replace("_fc", "_paper"), top))),
                    f"{100 * r['curved_fraction']:.0f} %"
                    if r and r.get("curved_fraction") is not None
                    else "–",
                ]
            out.append(f"| {obj} | " + " | ".join(cells) + " |")
    out += [
        "",
        "## Calibration: is the true final pose inside the predicted spread?",
        "",
        f"Inside = the true final position within {100 * COVER_DISTANCE:.0f} cm of the convex"
        " hull of the kept predictions' positions **and** the true yaw change within"
        f" {np.rad2deg(COVER_YAW):.0f}° of the range of predicted yaw changes (one prediction:"
        " within that distance and angle of it). Spread radius: mean distance of the kept"
        f" predictions from their centroid. {top} training pushes.",
        "",
        *_calibration_table(rows, objects, top),
        "",
        "## Predictive density: calibration, NLL and energy score",
        "",
        "Each prediction's density: a Gaussian mixture over the final (x, y, yaw), one"
        " component per kept prediction (softmax of the log-likelihoods), with the"
        " prediction's covariance; predictors without covariances (the paper's, baseline,"
        " oracle) as point predictions with σ = 5 mm / 0.5° (`metrics/density.py`)."
        " cover50 / cover90: share of pushes whose truth lies in the 50 % / 90 % highest-"
        "density region (calibrated: 0.50 / 0.90); NLL per m² rad; energy score over"
        " (x, y, 0.1 m · yaw).",
        "",
        *_density_table(rows, objects, top),
        "",
    ]
    if real:
        rr, rp = real["rows"], real["protocol"]
        robjs = list(rp["objects"])
        out += [
            "## Real-robot rows, in simulation (no robot: simulated Kinect noise ×"
            f" {rp['noise_scale']})",
            "",
            f"{sum(rp['pushes_per_object'].values())} straight pushes"
            f" ({', '.join(f'{k} {v}' for k, v in rp['pushes_per_object'].items())}),"
            f" {rp['query_poses']} query poses per link, {rp['repeats']} repeats; 500-push"
            " models; paper's real-robot numbers beside ours.",
            "",
        ]
        lines = _table_i(rr, robjs, 500, total_key="total_real")
        out += lines
        out += ["", *_calibration_table(rr, robjs, 500), ""]
        out += [*_density_table(rr, robjs, 500), ""]
    pics = summary.get("pictures", [])
    if pics:
        out += ["## Pushes with predictions (Fig. 3 style; RO+3OE, 500 pushes)", ""]
        out += [f"![{Path(p).stem}]({p})" for p in pics]
        out.append("")
    out.append(END)
    return "\n".join(out) + "\n"


HAND_WRITTEN_STUB = """# Results: the paper's study in the MuJoCo world

{generated}
## What agrees with the paper and what does not (hand-written)

(Written after reading the numbers above; `scripts/study.py --report-only` leaves this
part alone.)
"""


def write_results_md(summary: dict, path: Path) -> None:
    generated = generated_section(summary)
    if path.exists():
        text = path.read_text(encoding="utf-8")
        if BEGIN in text and END in text:
            head, rest = text.split(BEGIN, 1)
            _, tail = rest.split(END, 1)
            path.write_text(head + generated.rstrip("\n") + tail, encoding="utf-8")
            return
    path.write_text(HAND_WRITTEN_STUB.format(generated=generated), encoding="utf-8")


# ------------------------------------------------------------------ main


def machine() -> str:
    import platform

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{os.cpu_count()} cores, {cpu}, Python {platform.python_version()}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_run_arguments(parser, default_workers=2)
    parser.add_argument("--query-poses", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=4)
    parser.add_argument("--objects", default="", help="comma-separated (default: the paper's)")
    parser.add_argument("--real-query-poses", type=int, default=5)
    parser.add_argument("--real-repeats", type=int, default=2)
    parser.add_argument("--noise-scale", type=float, default=REAL_NOISE_SCALE)
    parser.add_argument("--budget", default="default")
    parser.add_argument("--data-dir", type=Path, default=ROOT / "build/datasets")
    parser.add_argument("--model-dir", type=Path, default=ROOT / "build/study/models")
    parser.add_argument("--out", type=Path, default=ROOT / "results/study")
    parser.add_argument("--results-md", type=Path, default=ROOT / "RESULTS.md")
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args(argv)
    command = "python scripts/study.py " + shlex.join(sys.argv[1:] if argv is None else argv)
    summary_path = args.out / "summary.json"
    if args.report_only:
        write_results_md(json.loads(summary_path.read_text(encoding="utf-8")), args.results_md)
        return 0

    from pioneer_push_predictor.evaluation import PAPER_OBJECTS, EvaluationSettings

    t0 = time.perf_counter()
    options = run_options(args)
    datasets = make_datasets(args.data_dir, options)
    models = make_models(datasets, args.model_dir)
    cube = tuple(str(models[f"cube_{n}"]) for n in SIZES)
    curved = str(models["cylinder_500"])
    objects = tuple(o for o in args.objects.split(",") if o) or PAPER_OBJECTS
    sim = EvaluationSettings(
        objects=objects,
        predictors=STUDY_PREDICTORS,
        query_poses=args.query_poses,
        repeats=args.repeats,
        budget=args.budget,
        models=cube,
        curved_model=curved,
        every_model=PAPER_PREDICTORS,
    )
    _log(f"simulated protocol: {objects}, {args.query_poses} query poses, {args.repeats} reps")
    sim_summary, sim_objects, _ = run_protocol(sim, options, args.out / "sim", command)
    _log("real-robot rows in simulation")
    real = EvaluationSettings(
        objects=REAL_OBJECTS,
        predictors=STUDY_PREDICTORS,
        query_poses=args.real_query_poses,
        repeats=args.real_repeats,
        budget=args.budget,
        models=cube[-1:],
        curved_model=curved,
        noise_scale=args.noise_scale,
        linear_only=True,
    )
    real_summary, _, _ = run_protocol(real, options, args.out / "real_robot_sim", command)
    _log("pictures")
    pictures = draw_pictures(sim_objects, sim, args.out / "pictures")
    full = (
        set(objects) == set(PAPER_OBJECTS)
        and args.query_poses == 50
        and args.repeats == 4
        and sum(sim_summary["protocol"]["pushes_per_object"].values()) >= 5000
    )
    summary = {
        "rows": sim_summary["rows"],
        "protocol": sim_summary["protocol"],
        "real_robot_sim": real_summary,
        "full_protocol": full,
        "command": command,
        "machine": machine(),
        "wall_minutes": (time.perf_counter() - t0) / 60.0,
        "finished": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "models": {k: os.path.relpath(v, ROOT) for k, v in models.items()},
        "plots": {
            "by_train_pushes": os.path.relpath(args.out / "sim/d_norm_by_train_pushes.png", ROOT),
            "by_object": os.path.relpath(args.out / "sim/d_norm_by_object.png", ROOT),
        },
        "pictures": pictures,
    }
    summary_path.write_text(json.dumps(summary, indent=2) + "\n", encoding="utf-8")
    write_results_md(summary, args.results_md)
    _log(f"wrote {summary_path} and {args.results_md} in {summary['wall_minutes']:.1f} min")
    return 0


if __name__ == "__main__":
    sys.exit(main())
