"""The shipped parameter file and the README list every predictor_node parameter."""

from __future__ import annotations

from pathlib import Path

import yaml

from pioneer_push_predictor.ros import predictor_node

ROOT = Path(__file__).resolve().parents[2]


def test_parameter_file_and_readme_name_every_parameter():
    names = {p[0] for p in predictor_node._PARAMETERS}
    params = yaml.safe_load((ROOT / "config/predictor_node.yaml").read_text("utf-8"))
    listed = set(params["predictor_node"]["ros__parameters"])
    assert names <= listed, f"missing in config/predictor_node.yaml: {sorted(names - listed)}"
    readme = (ROOT / "README.md").read_text("utf-8")
    missing = sorted(n for n in names if f"| `{n}` |" not in readme)
    assert not missing, f"missing in the README's predictor_node table: {missing}"


def test_physics_threads_reach_the_service_settings():
    values = {p[0]: p[1] for p in predictor_node._PARAMETERS}
    limits = yaml.safe_load((ROOT / "config/predictor_node.yaml").read_text("utf-8"))
    for key, value in limits["predictor_node"]["ros__parameters"].items():
        if key.startswith("limits."):
            values[key] = value
    values["physics_threads"] = 2
    assert predictor_node.config_from_parameters(values).service.physics_threads == 2
