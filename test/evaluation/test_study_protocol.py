"""Study additions to the protocol: shared repeats, linear-only pushes, flat + curved."""

from __future__ import annotations

import numpy as np
import pytest

from pioneer_push_predictor.evaluation import EvaluationError, EvaluationSettings, evaluate
from pioneer_push_predictor.evaluation.protocol import prediction_groups


def test_repeats_share_one_prediction_and_score_every_repeat(tiny_model):
    settings = EvaluationSettings(
        objects=("cuboid",),
        predictors=("baseline", "ro", "oracle"),
        links=("front",),
        query_poses=1,
        repeats=2,
        models=(str(tiny_model),),
        linear_only=True,
    )
    objects, outcomes = evaluate(settings)
    pushes = objects[0].pushes
    assert len(pushes) == 2  # one query pose x straight only x 2 repeats
    assert all(abs(p.action.angular_z) < 1e-12 for p in pushes)
    assert [len(g) for g in prediction_groups(pushes, True)] == [2]
    assert [len(g) for g in prediction_groups(pushes, False)] == [1, 1]
    ro = [o for o in outcomes if o.predictor == "ro"]
    assert [o.push for o in ro] == [0, 1]
    assert ro[0].time == ro[1].time  # one prediction ...
    # ... scored against each repeat's own outcome
    assert all(np.isfinite(o.d_norm).all() for o in ro)
    assert all(isinstance(o.covered, bool) and o.spread >= 0.0 for o in ro)


def test_flat_curved_needs_a_curved_model(tiny_model):
    with pytest.raises(EvaluationError, match="curved model"):
        EvaluationSettings(predictors=("ro_fc",), models=(str(tiny_model),))


def test_flat_curved_rows_record_the_model_set(tiny_model):
    settings = EvaluationSettings(
        objects=("cuboid",),
        predictors=("ro_fc",),
        links=("front",),
        query_poses=1,
        repeats=1,
        models=(str(tiny_model),),
        curved_model=str(tiny_model),
        linear_only=True,
    )
    _, outcomes = evaluate(settings)
    assert outcomes and all(o.model_set in ("flat", "curved") for o in outcomes)


def test_a_predictors_row_does_not_depend_on_the_other_predictors(tiny_model):
    """Its search is seeded by its name, not its place in the list: ``--predictors ro3oe``
    gives the row a study with every predictor gives (they once differed by up to 4 %)."""

    def ro3oe(predictors):
        settings = EvaluationSettings(
            objects=("cuboid",), predictors=predictors, links=("front",), query_poses=2,
            repeats=1, models=(str(tiny_model),), linear_only=True,
        )  # fmt: skip
        _, outcomes = evaluate(settings)
        return [o.d_norm.tolist() for o in outcomes if o.predictor == "ro3oe"]

    alone, behind = ro3oe(("ro3oe",)), ro3oe(("baseline", "ro", "ro3oe"))
    assert alone and alone == behind
