"""The learned predictors' error budget: ``results/error_budget/`` and a RESULTS.md section.

    python scripts/error_budget.py --workers 2            # ~30 min on 2 cores

Which error remains when each source is removed in turn (perception, contact, search,
model, transfer) beside the noise floor; see
:mod:`pioneer_push_predictor.evaluation.budget`. Needs the training set
(``build/datasets/training_set.npz``, made by ``make model``).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pioneer_push_predictor.config import shipped_model_path  # noqa: E402
from pioneer_push_predictor.evaluation.budget import (  # noqa: E402
    BudgetSettings,
    budget_markdown,
    error_budget,
)
from pioneer_push_predictor.experiments import RunOptions  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--model",
        default=str(shipped_model_path()),
        help="the model file (default: the shipped model)",
    )
    parser.add_argument(
        "--training-set",
        default=str(ROOT / "build/datasets/training_set.npz"),
        help="the push set the model was trained on (for the model floor)",
    )
    parser.add_argument("--objects", default="", help="comma-separated (default: the paper's 5)")
    parser.add_argument(
        "--query-poses", type=int, default=6, help="query poses per link and object (default 6)"
    )
    parser.add_argument(
        "--repeats",
        type=int,
        default=2,
        help="pushes per (query pose, action), friction resampled (default 2)",
    )
    parser.add_argument(
        "--search-groups",
        type=int,
        default=3,
        help="(query pose, action) groups per object searched with the paper's"
        " budget too (default 3; it costs ~25x the default)",
    )
    parser.add_argument(
        "--floor-pushes",
        type=int,
        default=100,
        help="training pushes predicted for the model floor (default 100)",
    )
    parser.add_argument("--workers", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument(
        "--out",
        type=Path,
        default=ROOT / "results/error_budget",
        help="output folder (default results/error_budget)",
    )
    args = parser.parse_args(argv)
    extra = {"objects": tuple(args.objects.split(","))} if args.objects else {}
    settings = BudgetSettings(
        model=args.model, training_set=args.training_set, query_poses=args.query_poses,
        repeats=args.repeats, search_groups=args.search_groups,
        floor_pushes=args.floor_pushes, **extra,
    )  # fmt: skip
    t0 = time.perf_counter()
    budget = error_budget(settings, RunOptions(args.workers, progress=True))
    budget["command"] = "python scripts/error_budget.py " + shlex.join(
        sys.argv[1:] if argv is None else argv
    )
    budget["minutes"] = round((time.perf_counter() - t0) / 60.0, 1)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "summary.json").write_text(json.dumps(budget, indent=2) + "\n", encoding="utf-8")
    text = budget_markdown(budget)
    (args.out / "budget.md").write_text(
        f"Made by `{budget['command']}` in {budget['minutes']} min.\n\n" + text, encoding="utf-8"
    )
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
