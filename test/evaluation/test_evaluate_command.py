"""``pioneer-push evaluate`` end to end on a tiny model, and its refusals."""

from __future__ import annotations

import json

import numpy as np

from pioneer_push_predictor.cli import main
from pioneer_push_predictor.evaluation import EvaluationSettings, evaluate
from pioneer_push_predictor.experiments import RunOptions

ROW_KEYS = {
    "object",
    "predictor",
    "train_pushes",
    "n",
    "d_norm_mean",
    "d_norm_std",
    "d_lin_mean",
    "d_ang_mean",
}


def test_evaluate_writes_summary_table_and_plots(tiny_model, tmp_path):
    out = tmp_path / "eval"
    code = main(
        [
            "evaluate",
            "--model",
            str(tiny_model),
            "--objects",
            "cuboid",
            "--predictors",
            "baseline,ro,ro3oe,oracle",
            "--query-poses",
            "2",
            "--repeats",
            "1",
            "--links",
            "front",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    rows = summary["rows"]
    assert all(ROW_KEYS <= set(r) for r in rows)
    assert {r["object"] for r in rows} == {"cuboid", "total"}
    by = {r["predictor"]: r for r in rows if r["object"] == "cuboid"}
    assert by["ro"]["n"] == 6 and by["ro"]["train_pushes"] == 20
    assert by["baseline"]["train_pushes"] == 0
    # The oracle (true shape, mean friction) is close; the baseline is not perfect.
    assert by["oracle"]["d_norm_mean"] < 0.1
    assert by["ro3oe"]["predictions"] >= by["ro3oe"]["n"]
    assert "best_d_norm_mean" in by["ro3oe"]
    assert summary["protocol"]["query_poses"] == 2
    assert "| cuboid |" in (out / "table.md").read_text()
    assert (out / "d_norm_by_object.png").stat().st_size > 1000


def test_evaluation_is_deterministic_and_worker_independent(tiny_model):
    settings = EvaluationSettings(
        objects=("cylinder",),
        predictors=("ro",),
        links=("side",),
        query_poses=2,
        repeats=1,
        models=(str(tiny_model),),
    )
    _, one = evaluate(settings, RunOptions(workers=1))
    _, two = evaluate(settings, RunOptions(workers=2))
    np.testing.assert_array_equal(
        np.concatenate([o.d_norm for o in one]), np.concatenate([o.d_norm for o in two])
    )


def test_evaluate_refuses_a_model_of_another_version(tiny_model, tmp_path, capsys):
    with np.load(tiny_model) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"]))
    meta["format_version"] = 99
    arrays["meta"] = np.array(json.dumps(meta))
    bad = tmp_path / "old.npz"
    np.savez(bad, **arrays)
    code = main(
        ["evaluate", "--model", str(bad), "--objects", "cuboid", "--out", str(tmp_path / "o")]
    )
    assert code == 1
    err = capsys.readouterr().err
    assert "format version 99" in err and "retrain" in err


def test_evaluate_refuses_unknown_predictors(tiny_model, tmp_path, capsys):
    code = main(
        [
            "evaluate",
            "--model",
            str(tiny_model),
            "--predictors",
            "ro,magic",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert code == 1
    assert "magic" in capsys.readouterr().err
