"""Where the centimetres go: an error budget of the learned predictors.

For the same test pushes as the evaluation (small protocol sizes, see
:class:`BudgetSettings`), each source of error is removed in turn and the error that
remains is reported:

- ``as evaluated``: the predictor as it runs;
- ``perception``: the object's true frame and centre instead of those estimated from the
  shot (the learned models see the shot's features as before);
- ``contact``: the feature nearest to the link face's centre (where the link touches) as
  the robot–object contact frame, instead of the frame annealed over the query density;
- ``search``: the paper's budget (500 × 100 × 100) instead of the default, on the first
  ``search_groups`` (query pose, action) groups of each object (it costs ≈ 25× more);
- ``model floor`` (the training shape): the training pushes predicted by models trained
  without the pushes of their own contact (k-fold over contacts), and ``in-sample``: by the
  model that was trained on them — the floor of the kernels and their conditioning;
- ``transfer``: the rows per object (training shape → the test cube, other view → other
  shapes);
- ``noise floor``: how far the outcomes of one push's repeats (other friction, nothing
  else) lie from each other, and the physics oracle.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np

from pioneer_push_predictor.evaluation.protocol import (
    EvaluationSettings,
    ObjectPushes,
    Outcome,
    PredictionJob,
    all_test_pushes,
    prediction_groups,
    prediction_jobs,
    score_job,
)
from pioneer_push_predictor.experiments import RunOptions, load_push_set, run_jobs, select_pushes
from pioneer_push_predictor.learning import (
    BUDGETS,
    PushModel,
    load_model,
    train_model,
)
from pioneer_push_predictor.metrics import pose_errors, predicted_true_poses
from pioneer_push_predictor.predictors import PredictorResources, PushQuery, build_predictor

#: The learned predictors the budget looks at.
BUDGET_PREDICTORS = ("ro_paper", "ro3oe_paper", "ro", "ro3oe")


@dataclass(frozen=True)
class BudgetSettings:
    """The budget's protocol: test ``objects``, ``query_poses`` per link and ``repeats``
    per action; the paper-budget search on ``search_groups`` groups per object; the model
    floor over ``folds`` folds of at most ``floor_pushes`` training pushes."""

    model: str
    training_set: str
    objects: tuple[str, ...] = (
        "test_cube", "cuboid", "triangular_prism", "rounded_triangular_prism", "cylinder",
    )  # fmt: skip
    predictors: tuple[str, ...] = BUDGET_PREDICTORS
    query_poses: int = 6
    repeats: int = 2
    search_groups: int = 3
    folds: int = 5
    floor_pushes: int = 100
    train_pushes: int = 500
    seed: int = 0


def _rows(outcomes: Sequence[Outcome], key: str) -> dict:
    groups: dict[tuple, list[Outcome]] = defaultdict(list)
    for o in outcomes:
        if o.error:
            continue
        groups[(o.obj, o.predictor)].append(o)
        groups[("total", o.predictor)].append(o)
    return {
        k: {
            "row": key,
            "object": k[0],
            "predictor": k[1],
            "n": len(v),
            "d_norm": float(np.mean([o.d_norm[0] for o in v])),
            "d_lin": float(np.mean([o.d_lin[0] for o in v])),
            "d_ang": float(np.mean([o.d_ang[0] for o in v])),
        }
        for k, v in groups.items()
    }


def _noise_floor(objects: Sequence[ObjectPushes]) -> list[dict]:
    """Mean error between the outcomes of the repeats of one push (friction only)."""
    out, total = [], []
    for op in objects:
        errs = []
        for members in prediction_groups(op.pushes, True):
            ends = [p.object_end for _, p in members]
            for e in ends[1:]:
                errs.append(pose_errors(ends[0], e[None]))
        if errs:
            row = {"row": "noise floor", "object": op.name, "predictor": "repeats", "n": len(errs),
                   "d_norm": float(np.mean([e.d_norm[0] for e in errs])),
                   "d_lin": float(np.mean([e.d_lin[0] for e in errs])),
                   "d_ang": float(np.mean([e.d_ang[0] for e in errs]))}  # fmt: skip
            out.append(row)
            total += errs
    if total:
        out.append({"row": "noise floor", "object": "total", "predictor": "repeats",
                    "n": len(total), "d_norm": float(np.mean([e.d_norm[0] for e in total])),
                    "d_lin": float(np.mean([e.d_lin[0] for e in total])),
                    "d_ang": float(np.mean([e.d_ang[0] for e in total]))})  # fmt: skip
    return out


@dataclass(frozen=True)
class FloorJob:
    """Predict training push ``row`` with ``predictor`` on the model of its fold."""

    fold_model: str
    training_set: str
    row: int
    predictor: str
    seed: int


def predict_floor(job: FloorJob) -> dict:
    """One model-floor prediction (module-level, for worker processes)."""
    from pioneer_push_predictor.experiments import worker_cache

    model = worker_cache(("model", job.fold_model), lambda: load_model(job.fold_model))
    push_set = worker_cache(("set", job.training_set), lambda: load_push_set(job.training_set))
    predictor = worker_cache(
        ("floor", job.fold_model, job.predictor),
        lambda: build_predictor(job.predictor, PredictorResources(model=model)),
    )
    push = push_set.training_pushes([job.row])[0]
    assert push.features is not None  # a push set's pushes carry their shot's features
    a = push_set.arrays
    query = PushQuery(push.features, push.link, push.link_pose, push.action)
    pred = predictor.predict(query, np.random.default_rng([job.seed, job.row]))
    err = pose_errors(
        a["object_end"][job.row], predicted_true_poses(pred, a["object_start"][job.row])
    )
    return {"d_norm": float(err.d_norm[0]), "d_lin": float(err.d_lin[0]),
            "d_ang": float(err.d_ang[0])}  # fmt: skip


def _fold_model(base: PushModel, push_set, rows, seed: int) -> PushModel:
    """A model trained on ``rows`` with ``base``'s settings (bandwidths, calibration)."""
    pushes = push_set.training_pushes(rows)
    model = train_model(push_set.features[0], push_set.contact_link_poses, pushes,
                        base.settings, seed, {"train_pushes": len(rows)})  # fmt: skip
    from pioneer_push_predictor.learning import with_bandwidths

    return with_bandwidths(model, base.settings.motion.bandwidths)


def model_floor(settings: BudgetSettings, options: RunOptions, workdir) -> list[dict]:
    """Leave-one-contact-fold-out and in-sample errors on the training pushes."""
    from pioneer_push_predictor.learning import save_model

    base = load_model(settings.model)
    push_set = load_push_set(settings.training_set)
    rows = select_pushes(push_set, settings.train_pushes, settings.seed)
    contact = push_set.arrays["contact_index"][rows]
    ids = np.unique(contact)
    gen = np.random.default_rng(settings.seed)
    fold_of = dict(zip(gen.permutation(ids), np.arange(len(ids)) % settings.folds, strict=True))
    held = gen.permutation(rows)[: settings.floor_pushes]
    jobs_loo, jobs_in = [], []
    for f in range(settings.folds):
        train_rows = np.array([r for r, c in zip(rows, contact, strict=True) if fold_of[c] != f])
        test_rows = [int(r) for r in held if fold_of[push_set.arrays["contact_index"][r]] == f]
        path = workdir / f"fold{f}.npz"
        save_model(_fold_model(base, push_set, train_rows, settings.seed), path)
        for p in settings.predictors:
            jobs_loo += [FloorJob(str(path), settings.training_set, r, p, settings.seed)
                         for r in test_rows]  # fmt: skip
    for p in settings.predictors:
        jobs_in += [FloorJob(settings.model, settings.training_set, int(r), p, settings.seed)
                    for r in held]  # fmt: skip
    out = []
    for name, jobs in (("model floor (held-out contacts)", jobs_loo),
                       ("in-sample (training pushes)", jobs_in)):  # fmt: skip
        results = run_jobs(predict_floor, jobs, options, name, "pred")
        for p in settings.predictors:
            r = [x for j, x in zip(jobs, results, strict=True) if j.predictor == p]
            out.append({"row": name, "object": "training_cube", "predictor": p, "n": len(r),
                        **{k: float(np.mean([x[k] for x in r])) for k in ("d_norm", "d_lin",
                                                                           "d_ang")}})  # fmt: skip
    return out


def error_budget(settings: BudgetSettings, options: RunOptions | None = None,
                 workdir=None) -> dict:  # fmt: skip
    """Every row of the budget (module docstring) and the settings that made it."""
    import tempfile
    from pathlib import Path

    options = options or RunOptions()
    ev = EvaluationSettings(
        objects=settings.objects, predictors=(*settings.predictors, "oracle", "baseline"),
        query_poses=settings.query_poses, repeats=settings.repeats, seed=settings.seed,
        models=(settings.model,),
    )  # fmt: skip
    objects = all_test_pushes(ev, options)
    base_jobs = prediction_jobs(objects, ev, ev.models)
    rows: list[dict] = []
    labels = {"": "as evaluated", "perception": "perception: true object frame",
              "contact": "contact: the touched feature as contact frame"}  # fmt: skip
    for variant, label in labels.items():
        jobs = [replace(j, variant=variant) for j in base_jobs
                if variant == "" or j.predictor in settings.predictors]  # fmt: skip
        outcomes = [o for g in run_jobs(score_job, jobs, options, label, "pred") for o in g]
        rows += list(_rows(outcomes, label).values())
    # Search: the same groups with the default and with the paper's budget.
    firsts: dict[tuple[str, str], list[PredictionJob]] = {}
    for j in base_jobs:
        if j.predictor in settings.predictors:
            firsts.setdefault((j.obj, j.predictor), []).append(j)
    subset = [j for js in firsts.values() for j in js[: settings.search_groups]]
    for budget in ("default", "paper"):
        jobs = [replace(j, budget=budget) for j in subset]
        outcomes = [o for g in run_jobs(score_job, jobs, options, f"search {budget}", "pred")
                    for o in g]  # fmt: skip
        rows += list(_rows(outcomes, f"search subset, {budget} budget").values())
    rows += _noise_floor(objects)
    with tempfile.TemporaryDirectory() as tmp:
        rows += model_floor(settings, options, Path(workdir or tmp))
    return {"settings": asdict(settings), "budgets": {k: asdict(v) for k, v in BUDGETS.items()},
            "rows": rows}  # fmt: skip


def budget_markdown(budget: dict) -> str:
    """The budget as Markdown tables: d_norm (d_lin) per row, predictor and object."""
    rows = budget["rows"]
    objects = list(dict.fromkeys(r["object"] for r in rows))
    order = list(dict.fromkeys(r["row"] for r in rows))
    lines = []
    predictors = list(dict.fromkeys(r["predictor"] for r in rows))
    for p in predictors:
        sub = [r for r in rows if r["predictor"] == p]
        if not sub:
            continue
        objs = [o for o in objects if any(r["object"] == o for r in sub)]
        head = "| row | " + " | ".join(objs) + " |"
        lines += [f"**{p}** — best prediction's d_norm (d_lin in cm)", "", head,
                  "|---" * (len(objs) + 1) + "|"]  # fmt: skip
        for name in order:
            cells = []
            for o in objs:
                r = next((r for r in sub if r["row"] == name and r["object"] == o), None)
                cells.append("–" if r is None else f"{r['d_norm']:.3f} ({100 * r['d_lin']:.1f})")
            if any(c != "–" for c in cells):
                lines.append(f"| {name} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)
