"""Do the object–environment experts help, per model set? A check on validation shapes.

The improved RO+kOE chooses the flat (cube) or the curved (cylinder) model set per push.
This script predicts the validation shapes' pushes (``pioneer_push_predictor/data/
validation_objects`` and ``examples/validation_objects``; contacts from the shipped model's
query density, every action once) with ``ro`` and ``ro3oe`` and reports the best
prediction's mean d_norm per model set and shape: where the OE experts make a set worse,
that set should predict with fewer of them. Only validation data is used. Writes
``summary.json`` under ``--out``.

    PYTHONPATH=$PWD python scripts/oe_check.py --workers 2

With ``--untrained-actions K`` each contact is pushed instead with ``K`` actions drawn from
its link's action range (none of them a trained action: the action-conditioned models
answer), and the rows are the same per model set and shape, plus per push length:

    PYTHONPATH=$PWD python scripts/oe_check.py --untrained-actions 3 --workers 2 \
        --out results/oe_check/untrained_actions

``--env-veto NATS`` scores the improved predictors with another object–environment veto
(``results/oe_check/env_veto/``).
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from pathlib import Path

from validation_shapes import (
    ShapeJob,
    add_check_arguments,
    best_d_norm,
    best_rows,
    shape_jobs,
    write_check,
)

from pioneer_push_predictor.experiments import validation_objects

ROOT = Path(__file__).resolve().parent.parent
#: The validation shapes: the package's (``experiments.validation_objects``) and the
#: examples' (none of them a test object).
SHAPES = (
    *(str(p) for p in validation_objects()),
    *sorted(str(p) for p in (ROOT / "examples/validation_objects").glob("*.yaml")),
)
PREDICTORS = ("ro", "ro3oe")


def predict(job: ShapeJob) -> list[tuple[str, str, float]]:
    """``(predictor, model set, best d_norm)`` of each predictor that answered."""
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import worker_cache
    from pioneer_push_predictor.learning import load_model
    from pioneer_push_predictor.predictors import PredictorResources, build_predictor

    model = worker_cache(("model", "default"), lambda: load_model(shipped_model_path()))
    out = []
    for name in PREDICTORS:
        predictor = worker_cache(
            ("predictor", name), lambda n=name: build_predictor(n, PredictorResources(model=model))
        )
        answer = best_d_norm(predictor, job)
        if answer is not None:
            pred, d = answer
            out.append((name, pred.notes.get("model_set", "flat"), d))
    return out


def main() -> int:
    from pioneer_push_predictor.config import shipped_model_path
    from pioneer_push_predictor.experiments import RunOptions, run_jobs, shape_pushes
    from pioneer_push_predictor.learning import load_model

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_check_arguments(parser, contacts=5)
    parser.add_argument("--env-veto", type=float, default=None, metavar="NATS",
                        help="the improved predictors' object–environment veto, not the "
                        "shipped one (predictors/learned.py: ENV_VETO; inf: none)")  # fmt: skip
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "oe_check")
    args = parser.parse_args()
    if args.env_veto is not None:
        import pioneer_push_predictor.predictors.learned as learned

        learned.ENV_VETO = args.env_veto  # read when the workers build their predictors
    t0 = time.perf_counter()
    options = RunOptions(workers=args.workers)
    model = load_model(shipped_model_path())
    shapes = shape_pushes(model, SHAPES, args.contacts, args.seed, options, args.world,
                          actions_per_contact=args.untrained_actions)  # fmt: skip
    jobs = shape_jobs(shapes)
    table: dict = defaultdict(lambda: defaultdict(list))
    for job, result in zip(jobs, run_jobs(predict, jobs, options, "validation", "push"),
                           strict=True):  # fmt: skip
        answered = dict((name, (ms, d)) for name, ms, d in result)
        if len(answered) < len(PREDICTORS):
            continue  # compare on the pushes both answered
        model_set = answered["ro3oe"][0]
        travel = job.push.action[0] * job.push.action[2]
        band = (
            "v·T < 0.3 m" if travel < 0.3 else "v·T 0.3–0.6 m" if travel < 0.6 else "v·T ≥ 0.6 m"
        )
        for name, (_, d) in answered.items():
            table[model_set][name].append(d)
            table[f"{model_set}/{job.shape}"][name].append(d)
            if args.untrained_actions:
                table[f"{model_set}/{band}"][name].append(d)
    command = (
        f"PYTHONPATH=$PWD python scripts/oe_check.py --contacts {args.contacts} "
        f"--seed {args.seed} --workers {args.workers}"
        + (f" --untrained-actions {args.untrained_actions}" if args.untrained_actions else "")
        + (f" --world {args.world}" if args.world != "nominal" else "")
        + (f" --env-veto {args.env_veto:g}" if args.env_veto is not None else "")
    )
    write_check(args.out, command, best_rows(table), (time.perf_counter() - t0) / 60.0)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
