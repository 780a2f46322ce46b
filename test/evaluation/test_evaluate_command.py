"""``pioneer-push evaluate`` end to end on a tiny model, and its refusals."""

from __future__ import annotations

import json

import numpy as np
import pytest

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


def test_evaluate_refuses_two_models_of_one_size(tiny_model, tmp_path, capsys):
    # Rows are per training-set size: the two would have been averaged into one row.
    import shutil

    copy = tmp_path / "copy.npz"
    shutil.copy(tiny_model, copy)
    models = f"{tiny_model},{copy}"
    code = main(["evaluate", "--model", models, "--objects", "cuboid", "--out", str(tmp_path)])
    assert code == 1
    err = capsys.readouterr().err
    assert "both have" in err and "separate runs" in err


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


def test_evaluate_any_actions_per_action_rows(tiny_model, tmp_path, capsys):
    """``--actions``: the tiny model with action-conditioned models (merged from its
    discrete ones) answers untrained actions, the paper's predictor refuses them, and an
    action outside every link's range is refused before anything runs."""
    from dataclasses import replace

    from pioneer_push_predictor.learning import (
        ACTION_RANGES,
        ActionBandwidths,
        load_model,
        save_model,
    )
    from pioneer_push_predictor.learning.actions import merge_action_models

    base = load_model(tiny_model)
    merged = merge_action_models(
        base.motion_models, ACTION_RANGES, ActionBandwidths(), base.contact_models,
        base.environment_model,
    )  # fmt: skip
    path = save_model(replace(base, motion_models=base.motion_models + tuple(merged)),
                      tmp_path / "actions.npz")  # fmt: skip
    out = tmp_path / "eval"
    args = ["evaluate", "--model", str(path), "--objects", "cuboid", "--links", "front,side",
            "--predictors", "baseline,ro,ro_paper", "--query-poses", "1",
            "--repeats", "1"]  # fmt: skip
    assert main([*args, "--actions", "0.15:5:3,0.08:-15:2", "--out", str(out)]) == 0
    rows = json.loads((out / "summary.json").read_text())["action_rows"]
    by = {(r["speed"], round(r["turn_rate_deg"]), r["predictor"]): r for r in rows}
    # 0.15 m/s, +5°/s: front and side; 0.08 m/s, −15°/s: the front link only.
    assert by[(0.15, 5, "ro")]["n"] == 2 and by[(0.08, -15, "ro")]["n"] == 1
    assert by[(0.15, 5, "ro_paper")]["failed"] == 2 and by[(0.15, 5, "ro_paper")]["n"] == 0
    row = by[(0.08, -15, "baseline")]
    assert row["length"] == 0.08 * 2
    assert row["d_lin_per_length"] == row["d_lin_mean"] / row["length"]
    assert "0.08, -15, 2 | 0.16 |" in (out / "table.md").read_text()
    capsys.readouterr()
    assert main([*args, "--actions", "0.15:5:9", "--out", str(tmp_path / "o")]) == 1
    assert "lies outside every link's range" in capsys.readouterr().err


def test_evaluate_in_a_world_file_records_it_and_refuses_a_bad_one(tiny_model, tmp_path, capsys):
    world = tmp_path / "grippy.yaml"
    world.write_text("hidden: {mass: [2.0, 3.0], bumper_friction: 0.9}\ncamera: nominal\n")
    out = tmp_path / "eval"
    args = ["evaluate", "--model", str(tiny_model), "--objects", "cuboid", "--links", "front",
            "--predictors", "baseline,physics,oracle,noise_floor", "--query-poses", "1",
            "--repeats", "1"]  # fmt: skip
    prior = ["--physics-prior", str(world)]
    assert main([*args, "--world", str(world), *prior, "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    protocol = summary["protocol"]
    assert protocol["world"] == str(world) and protocol["physics_prior"] == str(world)
    assert {r["predictor"] for r in summary["rows"]} >= {"physics", "noise_floor"}
    assert protocol["world_physics"]["file"] == str(world)
    assert protocol["world_physics"]["ranges"]["mass"] == [2.0, 3.0]
    assert protocol["world_physics"]["views"] == "the default mount"
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main([*args, "--physics-prior", "nominal", "--out", str(tmp_path / "o")])
    assert "the nominal world has no hidden-physics ranges" in capsys.readouterr().err
    world.write_text("hidden: {mass: [3.0, 2.0]}\n")
    with pytest.raises(SystemExit):
        main([*args, "--world", str(world), "--out", str(tmp_path / "o")])
    assert "hidden.mass must be finite with low <= high" in capsys.readouterr().err
