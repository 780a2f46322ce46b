"""``pioneer-push demo``, short: one push of the cylinder through the whole chain over DDS."""

from __future__ import annotations

import json

import pytest

pytest.importorskip("rclpy")

from pioneer_push_predictor.cli import main
from pioneer_push_predictor.commands import demo as demo_command
from pioneer_push_predictor.evaluation.push_outcome import (
    NAMED_ACTIONS,
    PushOutcome,
    errors_of,
    outcome_table,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_demo_runs_one_push_and_writes_a_picture(tmp_path, capsys, small_model_file):
    out = tmp_path / "demo"
    code = main([
        "demo", "--model", str(small_model_file), "--objects", "cylinder",
        "--actions", "straight", "--out", str(out), "--json",
    ])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    summary = json.loads(captured.out)
    assert summary == json.loads((out / "summary.json").read_text())
    (push,) = summary["pushes"]
    assert push["object"] == "cylinder" and push["link"] in ("front", "side")
    assert len(push["predictions"]) == 10
    for key in ("d_lin", "d_ang", "d_norm"):
        assert push["ours"][key] >= 0.0 and push["base"][key] >= 0.0
    # The push really happened: the cylinder moved, and the prediction is in its vicinity.
    moved = (
        sum((a - b) ** 2 for a, b in zip(push["truth"][:2], push["initial"][:2], strict=True))
        ** 0.5
    )
    assert moved > 0.02
    assert push["ours"]["d_lin"] < 0.3
    picture = out / "push_01_cylinder_straight.png"
    assert push["picture"] == str(picture)
    assert picture.read_bytes()[:8] == PNG_MAGIC
    assert "executing the push" in captured.err  # progress goes to stderr with --json
    assert "mean d_norm" in outcome_table([PushOutcome(**p) for p in summary["pushes"]])


def test_pose_errors_of_one_push_are_the_metrics():
    identity = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    turned = [0.4, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]  # 180° about z, 0.4 m away
    errors = errors_of(turned, identity)
    assert errors["d_lin"] == pytest.approx(0.4)
    assert errors["d_ang"] == pytest.approx(1.0)
    assert errors["d_norm"] == pytest.approx(0.5 + 0.5)


def test_the_command_offers_the_named_pushes():
    from pioneer_push_predictor.ros.demo import DemoSettings

    assert demo_command.ACTION_CHOICES == tuple(NAMED_ACTIONS)
    assert DemoSettings.__dataclass_fields__["actions"].default == demo_command.DEFAULT_ACTIONS


def test_demo_without_a_model_says_what_to_do(tmp_path, capsys):
    code = main(["demo", "--model", str(tmp_path / "none.npz"), "--out", str(tmp_path)])
    assert code == 2
    assert "no model at" in capsys.readouterr().err


def test_demo_pushes_an_untrained_action_with_the_shipped_model(tmp_path, capsys):
    """The shipped model's action-conditioned models answer a push of no trained action."""
    out = tmp_path / "demo"
    code = main(["demo", "--objects", "cuboid", "--actions", "0.15:7:3", "--out", str(out),
                 "--json"])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    (push,) = json.loads(captured.out)["pushes"]
    assert push["action"] == "0.15:7:3" and len(push["predictions"]) == 10
    assert push["ours"]["d_lin"] < 0.3
    assert (out / "push_01_cuboid_0.15_7_3.png").read_bytes()[:8] == PNG_MAGIC


def test_demo_refuses_a_push_it_cannot_read(tmp_path, capsys):
    with pytest.raises(SystemExit):
        main(["demo", "--actions", "0.15:7", "--out", str(tmp_path)])
    assert "a push is straight, left, right or V:W_DEG:T" in capsys.readouterr().err
