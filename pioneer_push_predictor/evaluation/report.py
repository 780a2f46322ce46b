"""``summary.json``, ``table.md`` (the layout of the paper's Table I) and PNG plots.

Rows (the ``summary.json`` keys of docs/interfaces.md): one per (object, predictor,
train_pushes), object ``total`` over all objects; ``train_pushes`` is 0 for the untrained
``baseline`` and ``oracle``. Statistics ``d_norm_mean``, ``d_norm_std``, ``d_lin_mean``,
``d_ang_mean`` are over **every kept prediction** of every push (the paper's "error
statistics for all predictions"); the ``best_*`` keys are over the single likeliest
prediction per push. ``n`` counts pushes, ``predictions`` the kept predictions, ``failed``
pushes the predictor refused (with a reason in ``errors``), ``seconds_mean`` the mean
prediction time (wall seconds in the worker: a loaded machine inflates it) and
``cpu_seconds_mean`` the mean CPU seconds of a prediction.

Calibration (beside those keys): ``cover_position``, ``cover_yaw``, ``cover`` the fraction
of pushes whose true final pose lies inside the kept predictions' spread (position within
``COVER_DISTANCE`` of their convex hull, yaw within ``COVER_YAW`` of their range, both),
``spread_mean`` (m) the spread's mean radius. Flat + curved rows add ``curved_fraction``:
the share of pushes predicted by the curved model set.

Predictive density (:mod:`pioneer_push_predictor.metrics.density`): ``cover50``,
``cover90`` the share of pushes whose true final ``(x, y, yaw)`` lies in the density's
50 % / 90 % region, ``nll`` (mean) and ``nll_median`` of −log p(truth), ``energy`` the mean
energy score (m).
"""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from pioneer_push_predictor.evaluation.protocol import (
    EvaluationSettings,
    ObjectPushes,
    Outcome,
    protocol_dict,
)
from pioneer_push_predictor.predictors import Needs, predictor_names, predictor_spec
from pioneer_push_predictor.sim.ensemble import TOPPLE_TILT, toppled

TOTAL = "total"


def predictor_label(name: str) -> str:
    """The predictor's name in tables and legends (e.g. ``RO+3OE``)."""
    return predictor_spec(name).label


def _rank(name: str) -> int:
    return predictor_names().index(name)


def _stats(group: Sequence[Outcome]) -> dict:
    ok = [o for o in group if not o.error]
    row: dict[str, Any] = {"n": len(ok), "failed": len(group) - len(ok)}
    if not ok:
        return row | {
            "d_norm_mean": None,
            "d_norm_std": None,
            "d_lin_mean": None,
            "d_ang_mean": None,
        }
    d_norm = np.concatenate([o.d_norm for o in ok])
    best = np.array([o.d_norm[0] for o in ok])
    row |= {
        "predictions": len(d_norm),
        "d_norm_mean": float(d_norm.mean()),
        "d_norm_std": float(d_norm.std()),
        "d_lin_mean": float(np.concatenate([o.d_lin for o in ok]).mean()),
        "d_ang_mean": float(np.concatenate([o.d_ang for o in ok]).mean()),
        "best_d_norm_mean": float(best.mean()),
        "best_d_norm_std": float(best.std()),
        "best_d_lin_mean": float(np.mean([o.d_lin[0] for o in ok])),
        "best_d_ang_mean": float(np.mean([o.d_ang[0] for o in ok])),
        "seconds_mean": float(np.mean([o.time for o in ok])),
        "cpu_seconds_mean": float(np.mean([o.cpu_time for o in ok])),
        "cover_position": float(np.mean([o.covered_position for o in ok])),
        "cover_yaw": float(np.mean([o.covered_yaw for o in ok])),
        "cover": float(np.mean([o.covered for o in ok])),
        "cover50": float(np.mean([o.cover50 for o in ok])),
        "cover90": float(np.mean([o.cover90 for o in ok])),
        "nll": float(np.mean([o.nll for o in ok])),
        "nll_median": float(np.median([o.nll for o in ok])),
        "energy": float(np.mean([o.energy for o in ok])),
        "spread_mean": float(np.mean([o.spread for o in ok])),
    }
    if any(o.model_set for o in ok):
        row["curved_fraction"] = float(np.mean([o.model_set == "curved" for o in ok]))
    return row


def summary_rows(outcomes: Sequence[Outcome], objects: Sequence[str]) -> list[dict]:
    """The ``rows`` of ``summary.json`` (objects in the order given, then ``total``)."""
    groups: dict[tuple, list[Outcome]] = defaultdict(list)
    for o in outcomes:
        groups[(o.obj, o.predictor, o.train_pushes)].append(o)
        groups[(TOTAL, o.predictor, o.train_pushes)].append(o)
    order = {name: i for i, name in enumerate([*objects, TOTAL])}
    rows = []
    for key in sorted(groups, key=lambda k: (order.get(k[0], len(order)), _rank(k[1]), k[2])):
        obj, predictor, train = key
        errors = sorted({o.error for o in groups[key] if o.error})
        row = {"object": obj, "predictor": predictor, "train_pushes": train}
        row |= _stats(groups[key])
        if errors:
            row["errors"] = errors[:5]
        rows.append(row)
    return rows


def write_summary(path: Path, rows: list[dict], protocol: dict, **extra) -> None:
    """``summary.json``: ``rows``, ``protocol`` and any ``extra`` keys (e.g. ``action_rows``)."""
    path.write_text(
        json.dumps({"rows": rows, "protocol": protocol, **extra}, indent=2) + "\n",
        encoding="utf-8",
    )


def action_rows(outcomes: Sequence[Outcome]) -> list[dict]:
    """Rows per (action, predictor, train_pushes) over every object, actions in the order
    first seen: ``speed`` (m/s), ``turn_rate_deg`` (deg/s), ``duration`` (s), ``length``
    ``L = v·T`` (m); ``d_norm_mean`` (``L`` = 0.4 m, as everywhere), ``d_norm_own_mean``
    (``d_ang/2 + d_lin/(2 v T)``: normalised by the action's own length), ``d_lin_mean``,
    ``d_lin_per_length`` (mean of ``d_lin / (v T)``), ``d_ang_mean``, ``best_d_norm_mean``;
    over every kept prediction, ``n`` pushes, ``failed`` refusals; ``cover50``, ``cover90``
    the share of pushes whose true final pose lies in the density's 50 % / 90 % region."""
    groups: dict[tuple, list[Outcome]] = defaultdict(list)
    for o in outcomes:
        groups[(tuple(o.action), o.predictor, o.train_pushes)].append(o)
    first: dict[tuple[float, ...], int] = {}
    for o in outcomes:
        first.setdefault(tuple(o.action), len(first))
    rows = []
    for key in sorted(groups, key=lambda k: (first[k[0]], _rank(k[1]), k[2])):
        (v, w, t), predictor, train = key
        length = v * t
        ok = [o for o in groups[key] if not o.error]
        row = {
            "speed": v, "turn_rate_deg": float(np.rad2deg(w)), "duration": t, "length": length,
            "predictor": predictor, "train_pushes": train, "n": len(ok),
            "failed": len(groups[key]) - len(ok),
        }  # fmt: skip
        if ok:
            d_lin = np.concatenate([o.d_lin for o in ok])
            d_ang = np.concatenate([o.d_ang for o in ok])
            row |= {
                "d_norm_mean": float(np.concatenate([o.d_norm for o in ok]).mean()),
                "d_norm_own_mean": float(np.mean(0.5 * d_ang + d_lin / (2.0 * length))),
                "d_lin_mean": float(d_lin.mean()),
                "d_lin_per_length": float(d_lin.mean() / length),
                "d_ang_mean": float(d_ang.mean()),
                "best_d_norm_mean": float(np.mean([o.d_norm[0] for o in ok])),
                "cover50": float(np.mean([o.cover50 for o in ok])),
                "cover90": float(np.mean([o.cover90 for o in ok])),
            }
        errors = sorted({o.error for o in groups[key] if o.error})
        if errors:
            row["errors"] = errors[:3]
        rows.append(row)
    return rows


def action_table_markdown(rows: Sequence[dict]) -> str:
    """Per action and predictor: ``d_norm`` (L = 0.4 m) / ``d_norm`` (L = v·T) /
    ``d_lin`` / ``d_lin`` ÷ ``v·T``."""
    columns = sorted({(r["predictor"], r["train_pushes"]) for r in rows},
                     key=lambda c: (_rank(c[0]), c[1]))  # fmt: skip
    actions = list(dict.fromkeys((r["speed"], r["turn_rate_deg"], r["duration"]) for r in rows))
    index = {
        ((r["speed"], r["turn_rate_deg"], r["duration"]), r["predictor"], r["train_pushes"]): r
        for r in rows
    }
    lines = [
        "# Per action: d_norm (L = 0.4 m) / d_norm (L = v·T) / d_lin (m) / d_lin ÷ v·T",
        "",
        "| action (m/s, °/s, s) | v·T (m) | "
        + " | ".join(predictor_label(p) for p, _ in columns)
        + " |",
        "|---" * (len(columns) + 2) + "|",
    ]
    for a in actions:
        cells = []
        for c in columns:
            r = index.get((a, *c))
            if r is None or "d_norm_mean" not in r:
                cells.append("–" if r is None else f"refused ({r['failed']})")
            else:
                cells.append(f"{r['d_norm_mean']:.3f} / {r['d_norm_own_mean']:.3f} / "
                             f"{r['d_lin_mean']:.3f} / {r['d_lin_per_length']:.3f}")  # fmt: skip
        lines.append(f"| {a[0]:g}, {a[1]:+.0f}, {a[2]:g} | {a[0] * a[2]:.2f} | "
                     + " | ".join(cells) + " |")  # fmt: skip
    return "\n".join(lines) + "\n"


def table_markdown(rows: list[dict], objects: Sequence[str], best: bool = False) -> str:
    """Table I: objects × predictors, ``mean ± std`` of ``d_norm`` (one column per learned
    predictor and training-set size)."""
    key_mean, key_std = (
        ("best_d_norm_mean", "best_d_norm_std") if best else ("d_norm_mean", "d_norm_std")
    )
    columns = sorted(
        {(r["predictor"], r["train_pushes"]) for r in rows},
        key=lambda c: (_rank(c[0]), c[1]),
    )
    names = [
        predictor_label(p)
        + (
            f" ({t})"
            if Needs.MODEL in predictor_spec(p).needs
            and len({c[1] for c in columns if c[0] == p}) > 1
            else ""
        )
        for p, t in columns
    ]
    lines = ["| Object | " + " | ".join(names) + " |", "|---" * (len(columns) + 1) + "|"]
    index = {(r["object"], r["predictor"], r["train_pushes"]): r for r in rows}
    for obj in [*objects, TOTAL]:
        cells = []
        for c in columns:
            r = index.get((obj, *c))
            if r is None or r.get(key_mean) is None:
                cells.append("–")
            else:
                cells.append(f"{r[key_mean]:.3f} ± {r[key_std]:.3f}")
        label = f"*{obj.capitalize()}*" if obj == TOTAL else obj
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def toppled_pushes(objects: Sequence[ObjectPushes]) -> dict[str, int]:
    """Per object, how many of its test pushes left it toppled
    (:func:`~pioneer_push_predictor.sim.ensemble.toppled`: every predictor scores an
    upright prediction against a fallen object there)."""
    return {o.name: int(sum(bool(toppled(p.object_end[3:])) for p in o.pushes)) for o in objects}


def write_table(path: Path, rows: list[dict], objects: Sequence[str], protocol: dict) -> None:
    text = [
        "# Average normalised error d_norm (mean ± std)",
        "",
        "Over all kept predictions (the paper's Table I statistic):",
        "",
        table_markdown(rows, objects),
        "Over the single best prediction per push:",
        "",
        table_markdown(rows, objects, best=True),
        f"Pushes per object and predictor: query poses {protocol['query_poses']} per link, "
        f"{protocol['repeats']} repeats per action; seed {protocol['seed']}; predictor budget "
        f"`{protocol['budget']}`.",
        "",
    ]
    toppled = {k: v for k, v in protocol.get("toppled_per_object", {}).items() if v}
    if toppled:
        counts = ", ".join(
            f"{name} {n} of {protocol['pushes_per_object'][name]}" for name, n in toppled.items()
        )
        text += [
            f"Test pushes that toppled the object (tilted more than "
            f"{np.rad2deg(TOPPLE_TILT):.0f}° at the end; an upright prediction cannot match "
            f"them): {counts}.",
            "",
        ]
    path.write_text("\n".join(text), encoding="utf-8")


def write_plots(out: Path, rows: list[dict], objects: Sequence[str]) -> list[Path]:
    """``d_norm_by_object.png`` (the paper's Fig. 4, right) and, with several training-set
    sizes, ``d_norm_by_train_pushes.png`` (Fig. 4, left)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = []
    top = max((r["train_pushes"] for r in rows), default=0)
    columns = [p for p in predictor_names() if any(r["predictor"] == p for r in rows)]
    fig, ax = plt.subplots(figsize=(8, 4))
    names = [*objects, TOTAL]
    width = 0.8 / max(len(columns), 1)
    for j, p in enumerate(columns):
        vals, errs = [], []
        for obj in names:
            r = next(
                (
                    r
                    for r in rows
                    if r["object"] == obj and r["predictor"] == p and r["train_pushes"] in (0, top)
                ),
                None,
            )
            vals.append(np.nan if r is None or r["d_norm_mean"] is None else r["d_norm_mean"])
            errs.append(0.0 if r is None or r["d_norm_std"] is None else r["d_norm_std"])
        x = np.arange(len(names)) + (j - (len(columns) - 1) / 2) * width
        ax.bar(x, vals, width, yerr=errs, capsize=2, label=predictor_label(p))
    ax.set_xticks(np.arange(len(names)), names, rotation=20, ha="right")
    ax.set_ylabel("d_norm")
    ax.set_title(f"Average normalised error by object ({top} training pushes)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = out / "d_norm_by_object.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    sizes = sorted({r["train_pushes"] for r in rows if r["train_pushes"]})
    if len(sizes) > 1:
        fig, ax = plt.subplots(figsize=(5, 4))
        for p in columns:
            pts = [
                (r["train_pushes"], r["d_norm_mean"])
                for r in rows
                if r["object"] == TOTAL and r["predictor"] == p and r["train_pushes"]
            ]
            if pts:
                ax.plot(*zip(*sorted(pts), strict=True), marker="o", label=predictor_label(p))
        ax.set_xlabel("training pushes")
        ax.set_ylabel("d_norm (total)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = out / "d_norm_by_train_pushes.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def write_report(
    out: Path,
    settings: EvaluationSettings,
    objects: Sequence[ObjectPushes],
    outcomes: Sequence[Outcome],
    command: str,
) -> Path:
    """What ``pioneer-push evaluate`` writes into ``out``: ``summary.json`` (rows, the
    protocol with the pushes per object and ``command``; with ``settings.actions`` also
    ``action_rows``), ``table.md`` (with a table per action) and the plots. Returns the
    path of ``table.md``."""
    names = [o.name for o in objects]
    protocol = protocol_dict(settings) | {
        "pushes_per_object": {o.name: len(o.pushes) for o in objects},
        "toppled_per_object": toppled_pushes(objects),
        "command": command,
    }
    rows = summary_rows(outcomes, names)
    out.mkdir(parents=True, exist_ok=True)
    extra = {"action_rows": action_rows(outcomes)} if settings.actions else {}
    write_summary(out / "summary.json", rows, protocol, **extra)
    table = out / "table.md"
    write_table(table, rows, names, protocol)
    if settings.actions:
        with open(table, "a", encoding="utf-8") as fh:
            fh.write("\n" + action_table_markdown(extra["action_rows"]))
    write_plots(out, rows, names)
    return table
