"""The validation shapes the study scripts run on by default (never a test object).

The training cube and cylinder, the package's validation shapes
(``pioneer_push_predictor/data/validation_objects``) and the examples' ones
(``examples/validation_objects``). Imported by the scripts beside it (``python
scripts/<name>.py`` puts this folder on the module path).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent


def validation_shapes() -> tuple[str, ...]:
    """Library names and object-file paths of every validation shape."""
    return ("training_cube", "training_cylinder", *validation_object_files())


def validation_object_files() -> list[str]:
    """The validation objects' files: the package's and the examples' (no training
    object, never a test object)."""
    from pioneer_push_predictor.experiments import validation_objects

    return [*(str(p) for p in validation_objects()), *example_validation_objects()]


def example_validation_objects() -> list[str]:
    """The object files of ``examples/validation_objects``, sorted (never a test object)."""
    return sorted(str(p) for p in (ROOT / "examples/validation_objects").glob("*.yaml"))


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


def add_check_arguments(parser, contacts: int) -> None:
    """The options every per-shape check takes: ``--contacts`` (default ``contacts``),
    ``--seed``, ``--workers``, ``--world``, ``--untrained-actions``."""
    parser.add_argument("--contacts", type=int, default=contacts,
                        help="contacts per link and shape")  # fmt: skip
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--world", choices=("nominal", "perturbed"), default="nominal",
                        help="the shots' and pushes' world")  # fmt: skip
    parser.add_argument("--untrained-actions", type=int, default=0, metavar="K",
                        help="push each contact with K actions drawn from its range")  # fmt: skip


@dataclass(frozen=True)
class ShapeJob:
    """One validation push: its shape's name, the shot's features, the push, a seed."""

    shape: str
    features: Any
    push: Any
    seed: int

    def query(self):
        """The push as a :class:`~pioneer_push_predictor.predictors.PushQuery`."""
        from pioneer_push_predictor.predictors import PushQuery

        p = self.push
        return PushQuery(self.features, p.link, p.link_pose, p.action, robot_pose=p.robot_start)


def shape_jobs(shapes, name=lambda sp: sp.name) -> list[ShapeJob]:
    """A job per push of ``shapes`` (:func:`~pioneer_push_predictor.experiments.shape_pushes`),
    named by ``name(shape)``, seeded by its place."""
    return [ShapeJob(name(sp), sp.shot.features, p, 1000 * i + j)
            for i, sp in enumerate(shapes) for j, p in enumerate(sp.pushes)]  # fmt: skip


def best_d_norm(predictor, job: ShapeJob):
    """``(prediction, its best d_norm)`` of ``predictor`` on ``job``; None when it refuses."""
    import numpy as np

    from pioneer_push_predictor.learning import LearningError
    from pioneer_push_predictor.metrics import pose_errors, predicted_true_poses
    from pioneer_push_predictor.predictors import PredictorError

    p = job.push
    try:
        pred = predictor.predict(job.query(), np.random.default_rng(job.seed))
    except (LearningError, PredictorError):
        return None
    err = pose_errors(p.object_end, predicted_true_poses(pred, p.object_start))
    return pred, float(err.d_norm[0])


def bandwidth_pairs(parser, option: str, pairs: list[str]) -> dict[str, float]:
    """``KEY=VALUE`` pairs of the repeatable ``option`` as MotionBandwidths replacements
    (``parser.error`` naming the fields otherwise)."""
    from dataclasses import fields

    from pioneer_push_predictor.learning.motion import MotionBandwidths

    known = [f.name for f in fields(MotionBandwidths)]
    out = {}
    for pair in pairs:
        key, _, value = pair.partition("=")
        if key not in known:
            parser.error(f"{option} {pair}: unknown bandwidth; known: {', '.join(known)}")
        try:
            out[key] = float(value)
        except ValueError:
            parser.error(f"{option} {pair}: the value must be a number")
    return out
