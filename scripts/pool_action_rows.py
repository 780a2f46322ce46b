"""Pool the per-action rows of an ``evaluate --actions`` run: mean ``d_norm`` (L = 0.4 m and
L = v·T) and ``d_lin / v·T`` per predictor over the paper's actions and over the others,
weighted by pushes, and RO+3OE over the baseline.

    python scripts/pool_action_rows.py OUT/summary.json
"""

from __future__ import annotations

import json
import sys

#: The paper's front twists (m/s, deg/s) at 4 s.
PAPER = {(0.1, 0), (0.1, 10), (0.1, -10)}


def _is_paper(row: dict) -> bool:
    return (row["speed"], round(row["turn_rate_deg"])) in PAPER and row["duration"] == 4.0


def main(path: str) -> None:
    rows = json.load(open(path, encoding="utf-8"))["action_rows"]
    pooled = {}
    for pred in sorted({r["predictor"] for r in rows}):
        for name, want in (("paper", True), ("untrained", False)):
            mine = [r for r in rows if r["predictor"] == pred and _is_paper(r) == want]
            rs = [r for r in mine if r["n"]]
            n = sum(r["n"] for r in rs)
            failed = sum(r["failed"] for r in mine)
            if not n:
                print(f"{pred:12s} {name:9s} no answers ({failed} refused)")
                continue

            def mean(key: str, rs=rs, n=n) -> float:
                return sum(r[key] * r["n"] for r in rs) / n

            pooled[(pred, name)] = mean("d_norm_mean")
            print(f"{pred:12s} {name:9s} actions {len(rs):2d} pushes {n:3d} "
                  f"d_norm {mean('d_norm_mean'):.3f} d_norm(L=vT) {mean('d_norm_own_mean'):.3f} "
                  f"d_lin/vT {mean('d_lin_per_length'):.3f} refused {failed}")  # fmt: skip
    for name in ("paper", "untrained"):
        if ("ro3oe", name) in pooled and ("baseline", name) in pooled:
            ratio = pooled[("ro3oe", name)] / pooled[("baseline", name)]
            print(f"ro3oe / baseline, {name}: {ratio:.2f}")


if __name__ == "__main__":
    main(sys.argv[1])
