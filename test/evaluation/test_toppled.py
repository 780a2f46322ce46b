"""Test pushes that topple the object are counted in summary.json and named in table.md."""

from __future__ import annotations

import json

import numpy as np

from pioneer_push_predictor.cli import main
from pioneer_push_predictor.sim.ensemble import TOPPLE_TILT, toppled


def test_toppled_orientations():
    upright = [0.0, 0.0, np.sin(0.4), np.cos(0.4)]  # a yaw only
    tilt = 0.5 * (TOPPLE_TILT + 0.01)
    fallen = [np.sin(tilt), 0.0, 0.0, np.cos(tilt)]
    leaning = [np.sin(0.5 * (TOPPLE_TILT - 0.01)), 0.0, 0.0, np.cos(0.5 * (TOPPLE_TILT - 0.01))]
    assert list(toppled(np.array([upright, fallen, leaning]))) == [False, True, False]
    assert bool(toppled(np.array(fallen)))


def test_a_slab_that_falls_over_is_reported(tmp_path):
    # A 2 cm thin slab standing up, 0.3 m tall: pushed by the bumper below its middle,
    # it falls over in some test pushes (the shipped model's side-link contacts, seed 0);
    # every predictor predicts it upright there.
    slab = tmp_path / "slab.yaml"
    slab.write_text("type: box\nsize: [0.02, 0.3, 0.3]\nmass: 0.5\n", encoding="utf-8")
    out = tmp_path / "eval"
    code = main(
        ["evaluate", "--objects", str(slab), "--predictors",
         "baseline", "--query-poses", "1", "--repeats", "1", "--links", "side", "--out", str(out)]
    )  # fmt: skip
    assert code == 0
    protocol = json.loads((out / "summary.json").read_text())["protocol"]
    fallen = protocol["toppled_per_object"]["slab"]
    assert 0 < fallen <= protocol["pushes_per_object"]["slab"]
    table = (out / "table.md").read_text()
    assert "toppled the object (tilted more than 30° at the end" in table
    assert f"slab {fallen} of {protocol['pushes_per_object']['slab']}" in table
