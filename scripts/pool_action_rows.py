"""Pool the per-action rows of ``evaluate --actions`` runs: mean ``d_norm`` (L = 0.4 m and
L = v·T), ``d_lin`` and ``d_lin / v·T`` per predictor over the paper's actions and over the
others (also by commanded length v·T), weighted by pushes, and each predictor over the
baseline.

    python scripts/pool_action_rows.py OUT/summary.json [OUT2/summary.json ...] [--json F]

Several summaries (e.g. one per link) are pooled together. Only the actions every predictor
that answers at all has answered are pooled (an action outside a link's trained range is
refused by the learned predictors and left out for all, so the ratios compare the same
pushes); the paper's predictors (``*_paper``), which refuse every untrained action, are
pooled over the actions they answer.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

#: The paper's twists (m/s, deg/s) at 4 s (front: 0, ±10; side: 0, +10).
PAPER = {(0.1, 0), (0.1, 10), (0.1, -10)}
KEYS = ("d_norm_mean", "d_norm_own_mean", "d_lin_mean", "d_lin_per_length")
#: Commanded push lengths v·T (m) the untrained actions are also pooled by: (low, high].
LENGTH_BINS = ((0.0, 0.3), (0.3, 0.6), (0.6, 2.0))


def _is_paper(row: dict) -> bool:
    return (row["speed"], round(row["turn_rate_deg"])) in PAPER and row["duration"] == 4.0


def _action(row: dict) -> tuple:
    return (row.get("link", ""), row["speed"], row["turn_rate_deg"], row["duration"])


def pool(rows: list[dict]) -> dict:
    """``{group: {predictor: {pushes, refused, actions, d_norm_mean, …}}}`` (module docstring)."""
    predictors = sorted({r["predictor"] for r in rows})
    out: dict[str, dict] = {}
    for group, want in (("paper", True), ("untrained", False)):
        mine = [r for r in rows if _is_paper(r) == want]
        free = [p for p in predictors if not p.endswith("_paper")]
        common = {_action(r) for r in mine}
        for p in free:
            answered = {_action(r) for r in mine if r["predictor"] == p and r["n"]}
            if answered:
                common &= answered
        out[group] = {}
        for p in predictors:
            rs = [r for r in mine if r["predictor"] == p]
            if p in free:
                rs = [r for r in rs if _action(r) in common]
            ok = [r for r in rs if r["n"]]
            n = sum(r["n"] for r in ok)
            entry = {"pushes": n, "refused": sum(r["failed"] for r in rs), "actions": len(ok)}
            if n:
                entry.update({k: sum(r[k] * r["n"] for r in ok) / n for k in KEYS})
            out[group][p] = entry
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("summaries", nargs="+", type=Path)
    parser.add_argument("--json", type=Path, help="write the pooled numbers here")
    args = parser.parse_args()
    rows = []
    for i, path in enumerate(args.summaries):
        summary = json.loads(path.read_text(encoding="utf-8"))
        links = summary["protocol"].get("links", [])
        for r in summary["action_rows"]:
            rows.append({**r, "link": f"{i}:{','.join(links)}"})
    pooled = pool(rows)
    for lo, hi in LENGTH_BINS:
        binned = [r for r in rows if _is_paper(r) or lo < r["length"] <= hi]
        pooled[f"untrained, v·T {lo:g}-{hi:g} m"] = pool(binned)["untrained"]
    for group, by_pred in pooled.items():
        base = by_pred.get("baseline", {})
        for pred, e in by_pred.items():
            if not e["pushes"]:
                print(f"{pred:12s} {group:9s} no answers ({e['refused']} refused)")
                continue
            line = (
                f"{pred:12s} {group:9s} actions {e['actions']:2d} pushes {e['pushes']:4d} "
                f"d_norm {e['d_norm_mean']:.3f} d_norm(L=vT) {e['d_norm_own_mean']:.3f} "
                f"d_lin {e['d_lin_mean']:.3f} d_lin/vT {e['d_lin_per_length']:.3f} "
                f"refused {e['refused']}"
            )
            if base.get("pushes") and pred != "baseline":
                line += " | / baseline: " + " ".join(
                    f"{e[k] / base[k]:.2f}" for k in ("d_norm_mean", "d_norm_own_mean")
                )
            print(line)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        record = {"summaries": [str(p) for p in args.summaries], "pooled": pooled}
        args.json.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
