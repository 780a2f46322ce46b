"""The shipped parameter file and the README list every predictor_node parameter."""

from __future__ import annotations

from pathlib import Path

import pytest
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


def _default_values() -> dict:
    """The node's parameter defaults, with the request caps of the shipped file."""
    values = {p[0]: p[1] for p in predictor_node._PARAMETERS}
    limits = yaml.safe_load((ROOT / "config/predictor_node.yaml").read_text("utf-8"))
    for key, value in limits["predictor_node"]["ros__parameters"].items():
        if key.startswith("limits."):
            values[key] = value
    return values


def test_physics_threads_reach_the_service_settings():
    values = _default_values()
    values["physics_threads"] = 2
    assert predictor_node.config_from_parameters(values).service.physics_threads == 2


def test_physics_members_reach_the_predictors(tiny_model):
    # 0 keeps the predictors' own ensemble; another size reaches physics and hybrid alike.
    from pioneer_push_predictor.learning import load_model
    from pioneer_push_predictor.predictors import PredictorResources, build_predictor
    from pioneer_push_predictor.predictors.physics import PHYSICS_MEMBERS

    values = _default_values()
    assert predictor_node.config_from_parameters(values).service.physics_members == 0
    values["physics_members"] = 6
    assert predictor_node.config_from_parameters(values).service.physics_members == 6
    values["physics_members"] = 10_000
    with pytest.raises(ValueError, match="physics_members"):
        predictor_node.config_from_parameters(values)
    default = build_predictor("physics", PredictorResources())
    assert default.settings.members == PHYSICS_MEMBERS
    six = PredictorResources(model=load_model(tiny_model), sim_members=6)
    assert build_predictor("physics", six).settings.members == 6
    assert build_predictor("hybrid", six).physics.settings.members == 6


def test_a_physics_prior_reaches_the_predictors(tiny_model, tmp_path):
    # A world file's hidden ranges become the physics and hybrid ensembles' prior; the
    # nominal world (it draws none) and a file that cannot be read are refused at start.
    from pioneer_push_predictor.learning import load_model
    from pioneer_push_predictor.predictors import PredictorResources, build_predictor
    from pioneer_push_predictor.predictors.physics import PHYSICS_PRIOR

    world = tmp_path / "heavy.yaml"
    world.write_text("hidden: {mass: [2.0, 4.0]}\n", encoding="utf-8")
    values = _default_values()
    assert predictor_node.config_from_parameters(values).service.physics_prior == ""
    values["physics_prior"] = f" {world} "
    assert predictor_node.config_from_parameters(values).service.physics_prior == str(world)
    for bad, reason in (("nominal", "no hidden-physics ranges"),
                        (str(tmp_path / "missing.yaml"), "cannot read")):  # fmt: skip
        values["physics_prior"] = bad
        with pytest.raises(ValueError, match=reason):
            predictor_node.config_from_parameters(values)
    assert build_predictor("physics", PredictorResources()).settings.prior == PHYSICS_PRIOR
    heavy = PredictorResources(model=load_model(tiny_model), sim_prior=str(world))
    assert build_predictor("physics", heavy).settings.prior.mass == (2.0, 4.0)
    assert build_predictor("hybrid", heavy).physics.settings.prior.mass == (2.0, 4.0)
