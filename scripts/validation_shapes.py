"""The validation shapes the study scripts run on by default (never a test object).

The training cube and cylinder, the package's validation shapes
(``pioneer_push_predictor/data/validation_objects``) and the examples' ones
(``examples/validation_objects``). Imported by the scripts beside it (``python
scripts/<name>.py`` puts this folder on the module path).
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def validation_shapes() -> tuple[str, ...]:
    """Library names and object-file paths of every validation shape."""
    from pioneer_push_predictor.experiments import validation_objects

    return (
        "training_cube",
        "training_cylinder",
        *(str(p) for p in validation_objects()),
        *sorted(str(p) for p in (ROOT / "examples/validation_objects").glob("*.yaml")),
    )


def best_rows(table: dict) -> dict:
    """``{key: {column: {"pushes", "best_d_norm"}}}`` of a check's ``table`` (per key and
    column, the best predictions' d_norm), keys sorted."""
    import numpy as np

    return {key: {col: {"pushes": len(v), "best_d_norm": float(np.mean(v))}
                  for col, v in per.items()} for key, per in sorted(table.items())}  # fmt: skip


def write_check(out: Path, command: str, rows: dict, minutes: float, width: int = 40,
                digits: int = 3) -> None:  # fmt: skip
    """A per-shape check's ``summary.json`` under ``out`` (the ``command``, its
    :func:`best_rows` and how long it took), and its rows printed, one per key."""
    import json

    summary = {"command": command, "rows": rows, "minutes": round(minutes, 1)}
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n", "utf-8")
    for key, per in rows.items():
        cells = "  ".join(f"{c} {v['best_d_norm']:.{digits}f}" for c, v in per.items())
        print(f"{key:{width}s} n={next(iter(per.values()))['pushes']:3d}  {cells}")
