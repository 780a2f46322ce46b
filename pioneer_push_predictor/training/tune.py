"""Kernel bandwidths tuned on the validation set only (paper §V-A, "model selection").

The motion models' bandwidths (:class:`~pioneer_push_predictor.learning.MotionBandwidths`:
the contact kernel 𝒦's ``contact_sigma_p``, ``contact_kappa``, ``curvature_factor`` and the
motion kernel 𝓜's ``motion_sigma_p``, ``motion_kappa``) do not change the stored kernels,
so each candidate is the trained model with other bandwidths (:func:`with_bandwidths`), no
retraining. The search is one pass of coordinate descent over :data:`GRID` from the
model's bandwidths: each parameter in turn takes the grid value with the lowest mean
``d_norm`` (over the kept predictions) of ``predictor`` on the validation pushes, the
others held. Contact-model bandwidths (which shape the query density) are not tuned.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace

import numpy as np

from pioneer_push_predictor.experiments.trainset import PushSet, select_pushes
from pioneer_push_predictor.learning import (
    MotionBandwidths,
    PredictorBudget,
    PushModel,
    PushPredictor,
    with_bandwidths,
)
from pioneer_push_predictor.learning.errors import LearningError

#: Candidate values per bandwidth (SI units; κ dimensionless).
GRID: dict[str, tuple[float, ...]] = {
    "motion_sigma_p": (0.005, 0.01, 0.02, 0.04),
    "motion_kappa": (100.0, 300.0, 1000.0, 3000.0),
    "contact_sigma_p": (0.005, 0.01, 0.02, 0.04),
    "contact_kappa": (25.0, 100.0, 400.0),
    "curvature_factor": (0.5, 1.0, 2.0),
}
#: The budget used while tuning (small: the ranking of bandwidths is what matters).
TUNING_BUDGET = PredictorBudget(candidates=30, samples_per_candidate=20, iterations=20)


@dataclass(frozen=True)
class TuningResult:
    """The chosen bandwidths, the validation score of every candidate tried (in order)."""

    chosen: MotionBandwidths
    start: MotionBandwidths
    trials: tuple[dict, ...]
    predictor: str
    validation_pushes: int

    def to_dict(self) -> dict:
        return {
            "chosen": asdict(self.chosen),
            "start": asdict(self.start),
            "predictor": self.predictor,
            "validation_pushes": self.validation_pushes,
            "budget": asdict(TUNING_BUDGET),
            "trials": list(self.trials),
        }


def validation_score(
    model: PushModel,
    validation: PushSet,
    rows: Sequence[int],
    num_env_contacts: int,
    seed: int,
) -> dict:
    """Mean ``d_norm`` (kept and best prediction) of the model on validation ``rows``."""
    from pioneer_push_predictor.metrics import pose_errors, predicted_true_poses

    predictor = PushPredictor(model, TUNING_BUDGET)
    a = validation.arrays
    kept, best, failed = [], [], 0
    for i in rows:
        push = validation.training_pushes([i])[0]
        try:
            pred = predictor.predict(
                push.features,
                push.action,
                link=push.link,
                link_pose=push.link_pose,
                num_env_contacts=num_env_contacts,
                rng=np.random.default_rng([seed, int(i)]),
            )
        except LearningError:
            failed += 1
            continue
        err = pose_errors(a["object_end"][i], predicted_true_poses(pred, a["object_start"][i]))
        kept.append(err.d_norm.mean())
        best.append(err.d_norm[0])
    if not kept:
        return {"d_norm_mean": float("inf"), "best_d_norm_mean": float("inf"), "failed": failed}
    return {
        "d_norm_mean": float(np.mean(kept)),
        "best_d_norm_mean": float(np.mean(best)),
        "failed": failed,
    }


def tune_bandwidths(
    model: PushModel,
    validation: PushSet,
    max_pushes: int = 200,
    num_env_contacts: int = 3,
    seed: int = 0,
    grid: dict[str, Sequence[float]] | None = None,
    progress: bool = False,
) -> TuningResult:
    """Coordinate descent over ``grid`` on (at most ``max_pushes``) validation pushes."""
    from tqdm import tqdm

    grid = grid or GRID
    rows = select_pushes(validation, max_pushes, seed)
    start = model.settings.motion.bandwidths
    current = start
    trials: list[dict] = []
    scores: dict[tuple, dict] = {}
    total = sum(len(v) for v in grid.values())
    bar = tqdm(total=total, desc="tuning", unit="trial", disable=not progress, leave=False)
    try:
        for name, values in grid.items():
            best_value, best_score = getattr(current, name), None
            for value in values:
                candidate = replace(current, **{name: float(value)})
                key = tuple(asdict(candidate).values())
                if key not in scores:
                    scores[key] = validation_score(
                        with_bandwidths(model, candidate),
                        validation,
                        rows,
                        num_env_contacts,
                        seed,
                    )
                    trials.append({"bandwidths": asdict(candidate), **scores[key]})
                score = scores[key]["d_norm_mean"]
                if best_score is None or score < best_score:
                    best_value, best_score = float(value), score
                bar.update()
            current = replace(current, **{name: best_value})
    finally:
        bar.close()
    predictor = f"ro{num_env_contacts}oe" if num_env_contacts else "ro"
    return TuningResult(current, start, tuple(trials), predictor, len(rows))
