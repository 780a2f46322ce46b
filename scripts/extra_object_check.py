"""Does the flat set's extra training object (the long box) help, and what does it cost?
A check on validation shapes.

Predicts the validation shapes' pushes (``pioneer_push_predictor/data/validation_objects``,
``examples/validation_objects`` and the long validation boxes of
``examples/validation_long_objects``; contacts from the shipped model's query density,
every action once) with the improved ``ro`` and ``ro3oe`` on the shipped model and on the
same model without its extra object's kernels (``primary``: the cube's alone, as before
the long box was added), and reports the best prediction's mean d_norm per shape. Only
validation data is used. Writes ``summary.json`` under ``--out``. ``--untrained-actions K``
pushes each contact with ``K`` actions drawn from its link's range instead (the
action-conditioned models answer); ``--model`` scores another model file, ``--object-sigma``
and ``--push-sigma`` other context bandwidths, ``--trend-ridge`` another ridge of the
experts' local trend (0: none), ``--bandwidth KEY=VALUE`` any other of the improved
predictors' bandwidths (a ``MotionBandwidths`` field, repeatable), ``--extra-weight`` another
weight of the extra object's kernels.

    PYTHONPATH=$PWD python scripts/extra_object_check.py --workers 2
    PYTHONPATH=$PWD python scripts/extra_object_check.py --workers 2 --world perturbed \\
        --out results/extra_object_check/perturbed
    PYTHONPATH=$PWD python scripts/extra_object_check.py --workers 2 --untrained-actions 3 \\
        --out results/extra_object_check/untrained_actions
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from dataclasses import replace
from pathlib import Path

from validation_shapes import (
    ShapeJob,
    add_check_arguments,
    bandwidth_pairs,
    best_d_norm,
    best_rows,
    shape_jobs,
    write_check,
)

from pioneer_push_predictor.experiments import validation_objects

ROOT = Path(__file__).resolve().parent.parent
LONG = tuple(sorted(str(p) for p in (ROOT / "examples/validation_long_objects").glob("*.yaml")))
SHAPES = (
    *(str(p) for p in validation_objects()),
    *sorted(str(p) for p in (ROOT / "examples/validation_objects").glob("*.yaml")),
    *LONG,
)
PREDICTORS = ("ro", "ro3oe")
MODELS = ("shipped", "primary")


#: The model file scored (``--model``) and the context bandwidths' replacements
#: (``--object-sigma``, ``--push-sigma``, ``--trend-ridge``); read by the workers when they
#: build their models.
MODEL_PATH: list[str] = []
CONTEXT: dict[str, float] = {}
#: ``--extra-weight``: the extra object's kernels' weight relative to the primary's (1:
#: every kernel alike, as trained).
EXTRA_WEIGHT: list[float] = []


def reweighted(model, weight: float):
    """``model`` with each motion model's extra-object kernels weighted ``weight`` times a
    primary kernel (the familiarity references computed again)."""
    from pioneer_push_predictor.learning import with_known_supports

    out = []
    for mm in model.motion_models:
        n = mm.primary_kernels
        if n is not None:
            w = mm.weights.copy()
            w[n:] *= weight
            extra = {"known_support": ()} if hasattr(mm, "known_support") else {}
            mm = replace(mm, weights=w / w.sum(), **extra)
        out.append(mm)
    return with_known_supports(replace(model, motion_models=tuple(out)))


def _model(which: str):
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import worker_cache
    from pioneer_push_predictor.learning import load_model, with_extra_object

    def load():
        model = load_model(MODEL_PATH[0] if MODEL_PATH else shipped_model_path())
        if CONTEXT:
            s = model.settings
            bandwidths = replace(s.motion.context_bandwidths, **CONTEXT)
            motion = replace(s.motion, context_bandwidths=bandwidths)
            model = replace(model, settings=replace(s, motion=motion))
        if EXTRA_WEIGHT:
            model = reweighted(model, EXTRA_WEIGHT[0])
        return model if which == "shipped" else with_extra_object(model, ())

    return worker_cache(("extra_object_check", which), load)


def predict(job: ShapeJob) -> list[tuple[str, str, float]]:
    """``(model, predictor, best d_norm)`` of each predictor that answered."""
    from pioneer_push_predictor.experiments import worker_cache
    from pioneer_push_predictor.predictors import PredictorResources, build_predictor

    out = []
    for which in MODELS:
        for name in PREDICTORS:
            predictor = worker_cache(
                ("extra_object_check", which, name),
                lambda n=name, w=which: build_predictor(n, PredictorResources(model=_model(w))),
            )
            answer = best_d_norm(predictor, job)
            if answer is not None:
                out.append((which, name, answer[1]))
    return out


def main() -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import RunOptions, run_jobs, shape_pushes
    from pioneer_push_predictor.learning import load_model

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_check_arguments(parser, contacts=4)
    parser.add_argument("--model", type=Path, default=shipped_model_path(),
                        help="the model file to score (default: the shipped one)")  # fmt: skip
    parser.add_argument("--object-sigma", type=float, default=None, metavar="M",
                        help="the context bandwidth of the object's centre instead of the "
                        "model's (m)")  # fmt: skip
    parser.add_argument("--push-sigma", type=float, default=None, metavar="M",
                        help="the link position's context bandwidth instead (m)")  # fmt: skip
    parser.add_argument("--trend-ridge", type=float, default=None, metavar="R",
                        help="the experts' local-trend ridge instead (0: off)")  # fmt: skip
    parser.add_argument("--bandwidth", action="append", default=[], metavar="KEY=VALUE",
                        help="another of the improved predictors' bandwidths, e.g. "
                        "motion_sigma_p=0.03 (repeatable)")  # fmt: skip
    parser.add_argument("--extra-weight", type=float, default=None, metavar="W",
                        help="weigh the extra object's kernels W times a primary one")  # fmt: skip
    parser.add_argument("--out", type=Path, default=ROOT / "results/extra_object_check/nominal")
    args = parser.parse_args()
    if args.extra_weight is not None:
        EXTRA_WEIGHT.append(args.extra_weight)
    MODEL_PATH.append(str(args.model))
    for key in ("object_sigma", "push_sigma", "trend_ridge"):
        if getattr(args, key) is not None:
            CONTEXT[key] = getattr(args, key)
    CONTEXT.update(bandwidth_pairs(parser, "--bandwidth", args.bandwidth))
    t0 = time.perf_counter()
    options = RunOptions(workers=args.workers)
    model = load_model(args.model)
    shapes = shape_pushes(model, SHAPES, args.contacts, args.seed, options, args.world,
                          actions_per_contact=args.untrained_actions)  # fmt: skip
    jobs = shape_jobs(shapes, lambda sp: Path(sp.name).stem)
    long_names = {Path(s).stem for s in LONG}
    table: dict = defaultdict(lambda: defaultdict(list))
    for job, result in zip(jobs, run_jobs(predict, jobs, options, "validation", "push"),
                           strict=True):  # fmt: skip
        if len(result) < len(MODELS) * len(PREDICTORS):
            continue  # compare on the pushes every model and predictor answered
        group = "long validation boxes" if job.shape in long_names else "other validation shapes"
        for which, name, d in result:
            for key in (job.shape, group, "all"):
                table[key][f"{name} ({which})"].append(d)
    command = (
        f"PYTHONPATH=$PWD python scripts/extra_object_check.py --contacts {args.contacts} "
        f"--seed {args.seed} --workers {args.workers}"
        + (f" --world {args.world}" if args.world != "nominal" else "")
        + (f" --untrained-actions {args.untrained_actions}" if args.untrained_actions else "")
        + (f" --model {args.model}" if args.model != shipped_model_path() else "")
        + "".join(
            f" --{k.replace('_', '-')} {v:g}"
            if k in ("object_sigma", "push_sigma", "trend_ridge")
            else f" --bandwidth {k}={v:g}"
            for k, v in CONTEXT.items()
        )
        + (f" --extra-weight {args.extra_weight:g}" if args.extra_weight is not None else "")
    )
    minutes = (time.perf_counter() - t0) / 60.0
    write_check(args.out, command, best_rows(table), minutes, width=32, digits=4)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
