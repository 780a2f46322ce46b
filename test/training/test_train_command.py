"""``pioneer-push train``: dataset → model file, --max-pushes, tuning, version refusal."""

from __future__ import annotations

import json

import numpy as np

from pioneer_push_predictor.cli import main
from pioneer_push_predictor.config import shipped_model_path
from pioneer_push_predictor.experiments import load_push_set
from pioneer_push_predictor.learning import load_model
from pioneer_push_predictor.learning.motion import TREND_RIDGE
from pioneer_push_predictor.training import tune as tune_module


def test_train_writes_a_model_with_its_provenance(tiny_set, tmp_path):
    out = tmp_path / "m.npz"
    assert (
        main(
            [
                "train",
                "--data",
                str(tiny_set),
                "--out",
                str(out),
                "--max-pushes",
                "10",
                "--seed",
                "2",
            ]
        )
        == 0
    )
    model = load_model(out)
    assert model.seed == 2 and model.info["train_pushes"] == 10
    assert sum(len(m) for m in model.motion_models if m.kind == "robot") == 10
    report = json.loads(out.with_suffix(".json").read_text())
    assert report["train_pushes"] == 10 and "settings" in report
    # Same seed, same model.
    again = tmp_path / "again.npz"
    main(
        [
            "train",
            "--data",
            str(tiny_set),
            "--out",
            str(again),
            "--max-pushes",
            "10",
            "--seed",
            "2",
        ]
    )
    for a, b in zip(model.motion_models, load_model(again).motion_models, strict=True):
        np.testing.assert_array_equal(a.m, b.m)


def test_tuning_picks_from_the_grid_and_records_it(tiny_set, tmp_path, monkeypatch):
    grid = {"motion_sigma_p": (0.01, 0.04), "motion_kappa": (300.0,)}
    monkeypatch.setattr(tune_module, "GRID", grid)
    monkeypatch.setattr(tune_module, "CONTEXT_GRID", {"object_sigma": (0.01, 0.02)})
    out = tmp_path / "tuned.npz"
    code = main(
        ["train", "--data", str(tiny_set), "--validation", str(tiny_set), "--out", str(out),
         "--tune-pushes", "8", "--shape-contacts", "0"]
    )  # fmt: skip
    assert code == 0
    record = json.loads((tmp_path / "tuned.tuning.json").read_text())
    assert len(record["paper"]["trials"]) == 3
    paper = record["paper"]["chosen"]
    assert paper["motion_sigma_p"] in grid["motion_sigma_p"] and paper["motion_kappa"] == 300.0
    context = record["context"]["chosen"]
    assert context["object_sigma"] in (0.01, 0.02) and context["motion_kappa"] == 300.0
    calibration = record["calibration"]["chosen"]
    assert calibration["scale"] > 0 and calibration["sigma_xy"] > 0
    model = load_model(out)
    assert model.settings.motion.bandwidths.motion_sigma_p == paper["motion_sigma_p"]
    assert model.settings.motion.bandwidths.object_sigma == 0.0
    assert model.settings.motion.context_bandwidths.object_sigma == context["object_sigma"]
    # The improved predictors are tuned, and shipped, with their kernels' local trend.
    assert context["trend_ridge"] == TREND_RIDGE > 0.0 and paper["trend_ridge"] == 0.0
    assert model.settings.motion.context_bandwidths.trend_ridge == TREND_RIDGE
    assert model.settings.calibration.sigma_xy == calibration["sigma_xy"]
    # One calibration, RO+3OE's, shared by RO (RO's own is fitted only on request).
    assert record["calibration"]["predictor"] == "ro3oe"
    assert "ro_calibration" not in record and model.settings.ro_calibration is None
    assert all(m.bandwidths.motion_kappa == 300.0 for m in model.motion_models)
    assert model.info["tuning"]["paper"] == paper


def test_train_refuses_bad_inputs(tmp_path, capsys):
    assert (
        main(["train", "--data", str(tmp_path / "none.npz"), "--out", str(tmp_path / "m.npz")])
        == 1
    )
    assert "does not exist" in capsys.readouterr().err
    assert main(["train", "--out", str(tmp_path / "m.npz")]) == 2


def test_the_shipped_model_loads():
    model = load_model(shipped_model_path())
    assert model.info["train_pushes"] == 500
    assert "tuning" in model.info
    assert shipped_model_path().stat().st_size < 5_000_000
    assert load_push_set  # the datasets it came from are made by `train --default`


def test_train_adds_action_models_to_a_base_model(tiny_model, tiny_action_set, tmp_path):
    from pioneer_push_predictor.learning import (
        ACTION_RANGES,
        Action,
        LearningError,
        action_models,
        find_motion_model,
    )
    from pioneer_push_predictor.robot import Link

    out = tmp_path / "actions.npz"
    code = main(["train", "--base-model", str(tiny_model), "--action-data", str(tiny_action_set),
                 "--out", str(out)])  # fmt: skip
    assert code == 0
    model, base = load_model(out), load_model(tiny_model)
    added = action_models(model.motion_models)
    assert {(m.link, m.kind) for m in added} == {(lk, k) for lk in (Link.FRONT, Link.SIDE)
                                                for k in ("robot", "environment")}  # fmt: skip
    assert sum(len(m) for m in added if m.kind == "robot") == 18
    assert all(m.action_range == ACTION_RANGES[m.link] for m in added)  # the set's plan
    # The discrete models of the base model are kept as they were.
    assert len(model.motion_models) == len(base.motion_models) + 4
    found = find_motion_model(model.motion_models, Link.FRONT, Action(0.2, -0.2, 5.5), "robot")
    assert found.model in added
    try:
        find_motion_model(model.motion_models, Link.SIDE, Action(0.2, -0.2, 5.5), "robot")
    except LearningError as err:
        assert "outside the trained range (vx 0.05..0.3 m/s, wz 0..20 deg/s, 1..6 s)" in str(err)
    else:
        raise AssertionError("a right turn of the side link must be refused")
    report = json.loads(out.with_suffix(".json").read_text())
    assert report["action_models"]["train_pushes"] == 18


def test_adding_action_models_in_place_keeps_the_base_report(
    tiny_model, tiny_action_set, tmp_path
):
    """The shipped model gets its action models in place: its own report and tuning record
    stay, the action models' entries (and the command that added them) are added."""
    import shutil

    base = tmp_path / "shipped.npz"
    shutil.copy(tiny_model, base)
    base_report = {"model": str(base), "train_pushes": 7, "command": "pioneer-push train --x",
                   "tuning": {"paper": {"motion_kappa": 1.0}}}  # fmt: skip
    base.with_suffix(".json").write_text(json.dumps(base_report))
    (tmp_path / "shipped.tuning.json").write_text(json.dumps({"paper": {"trials": [1, 2]}}))
    code = main(["train", "--base-model", str(base), "--action-data", str(tiny_action_set),
                 "--out", str(base)])  # fmt: skip
    assert code == 0
    report = json.loads(base.with_suffix(".json").read_text())
    assert report["train_pushes"] == 7 and report["command"] == "pioneer-push train --x"
    assert report["tuning"] == base_report["tuning"]
    assert report["action_models"]["train_pushes"] == 18
    assert report["action_models"]["command"].startswith("pioneer-push train")
    record = json.loads((tmp_path / "shipped.tuning.json").read_text())
    assert record == {"paper": {"trials": [1, 2]}}  # no action tuning: the record as it was
    info = load_model(base).info
    assert info["action_models"]["command"] == report["action_models"]["command"]


def test_action_bandwidths_are_tuned_on_the_validation_set(
    tiny_model, tiny_action_set, tmp_path, monkeypatch
):
    from pioneer_push_predictor.learning import action_models
    from pioneer_push_predictor.training import actions as actions_module

    monkeypatch.setattr(actions_module, "ACTION_GRID", {"scaling": (0.0, 1.0),
                                                        "turn_sigma": (0.1, 0.4)})  # fmt: skip
    out = tmp_path / "tuned.npz"
    code = main(["train", "--base-model", str(tiny_model), "--action-data", str(tiny_action_set),
                 "--action-validation", str(tiny_action_set), "--action-tune-pushes", "4",
                 "--out", str(out)])  # fmt: skip
    assert code == 0
    record = json.loads((tmp_path / "tuned.tuning.json").read_text())["actions"]
    assert record["validation_pushes"] == 4 and len(record["trials"]) == 3  # 1 shared start
    scores = {(t["bandwidths"]["scaling"], t["bandwidths"]["turn_sigma"]): t["d_norm_mean"]
              for t in record["trials"]}  # fmt: skip
    chosen = record["chosen"]
    assert scores[(chosen["scaling"], chosen["turn_sigma"])] == min(scores.values())
    assert all(m.action_bandwidths.scaling == chosen["scaling"]
               for m in action_models(load_model(out).motion_models))  # fmt: skip
    report = json.loads(out.with_suffix(".json").read_text())
    assert report["tuning"]["actions"] == chosen
    # Then the density's widening at untrained actions is fitted on the same set.
    density = record["density"]
    cal = load_model(out).settings.calibration
    widening = (cal.untrained_action_factor, cal.untrained_travel_exponent)
    assert tuple(density["chosen"].values()) == widening
    assert density["pushes"] >= 5 and density["after"]["nll"] <= density["before"]["nll"]
    assert "ro_density" not in record and load_model(out).settings.ro_calibration is None
