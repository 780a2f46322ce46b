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
