"""``collect`` end to end: an L-shaped prism file → a dataset, independent of --workers."""

from __future__ import annotations

import numpy as np

from pioneer_push_predictor.cli import main
from pioneer_push_predictor.experiments import CollectPlan, RunOptions, collect
from pioneer_push_predictor.sim.objects import LIBRARY_DIR, parse_object


def test_collect_command_writes_a_documented_dataset(tmp_path):
    out = tmp_path / "x.npz"
    code = main(
        [
            "collect",
            "--object",
            str(LIBRARY_DIR / "l_prism.yaml"),
            "--link",
            "front",
            "--contacts",
            "3",
            "--rollouts",
            "1",
            "--out",
            str(out),
            "--seed",
            "4",
        ]
    )
    assert code == 0
    data = np.load(out)
    assert data["object_trajectory"].shape == (3, 41, 7)
    assert data["robot_start"].shape == (3, 7) and data["twist"].shape == (3, 2)
    assert data["link_touched"].all()
    assert parse_object(str(data["object_yaml"])).name == "object"
    assert ((0.15 <= data["friction"]) & (data["friction"] <= 0.35)).all()
    assert out.with_suffix(".json").exists()


def test_collect_is_deterministic_across_workers():
    plan = CollectPlan("training_cube", link="side", contacts=2, rollouts=2, duration=1.0)
    a = collect(plan, seed=3)
    b = collect(
        plan,
        seed=3,
        options=RunOptions(workers=2),
    )
    one, two = a.to_arrays(), b.to_arrays()
    assert list(one) == list(two)
    for key in one:
        np.testing.assert_array_equal(one[key], two[key], err_msg=key)


def test_bad_object_fails_cleanly(tmp_path, capsys):
    code = main(["collect", "--object", "nothing_like_it", "--out", str(tmp_path / "y.npz")])
    assert code == 1
    assert "unknown object" in capsys.readouterr().err


def test_collect_action_range_draws_inside_the_given_ranges(tmp_path, capsys):
    """``--action-range`` with narrowed ranges: the side link keeps only left turns."""
    import json

    from pioneer_push_predictor.experiments import load_push_set

    out = tmp_path / "a.npz"
    args = ["collect", "--query-density", "--object", "training_cube", "--link", "side",
            "--contacts", "2", "--rollouts", "1", "--action-range", "--actions-per-contact",
            "2", "--speed-range", "0.1", "0.2", "--duration-range", "1", "2"]  # fmt: skip
    assert main([*args, "--turn-range", "-10", "15", "--out", str(out), "--seed", "1"]) == 0
    pushes = load_push_set(out).training_pushes()
    assert len(pushes) == 4 and len({p.action for p in pushes}) == 4
    for p in pushes:
        assert 0.1 <= p.action.linear_x <= 0.2 and 1.0 <= p.action.duration <= 2.0 + 1e-9
        assert 0.0 <= p.action.angular_z <= np.deg2rad(15.0)
    turn = json.loads(out.with_suffix(".json").read_text())["plan"]["action_ranges"]["side"]
    assert turn["turn_rate"] == [0.0, np.deg2rad(15.0)]
    capsys.readouterr()
    bad = main([*args, "--turn-range", "-10", "-5", "--out", str(tmp_path / "b.npz")])
    assert bad == 2 and "turn rate range must be finite with low <= high" in capsys.readouterr()[1]
