"""World files: a world of one's own, read from YAML, in real MuJoCo."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from pioneer_push_predictor.camera import CameraMount
from pioneer_push_predictor.experiments.shot import object_pose_on_ground, take_shot
from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
from pioneer_push_predictor.sim import World, contact_faces, robot_pose_for_contact
from pioneer_push_predictor.sim.errors import SimError
from pioneer_push_predictor.sim.hidden import (
    PERTURBED_NOISE,
    PERTURBED_RANGES,
    WorldKind,
    ranges_dict,
    resolve_world,
)

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "worlds"


def write(tmp_path: Path, text: str, name: str = "world.yaml") -> str:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return str(path)


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.yaml")), ids=lambda p: p.stem)
def test_the_example_worlds_load(path):
    physics = resolve_world(path)
    assert physics.kind is WorldKind.PERTURBED and physics.source == str(path)


def test_a_world_file_replaces_only_the_ranges_it_names(tmp_path):
    path = write(tmp_path, "hidden:\n  mass: [1.5, 4.0]\n  ground_friction: 0.5\n")
    physics = resolve_world(path)
    assert physics.ranges.mass == (1.5, 4.0)
    assert physics.ranges.ground_friction == (0.5, 0.5)
    assert physics.ranges.bumper_friction == PERTURBED_RANGES.bumper_friction
    assert physics.noise == PERTURBED_NOISE and physics.random_views
    world = World.from_object("training_cube", world=path)
    for seed in range(50):
        hidden = world.sample_hidden(seed)
        assert 1.5 <= hidden.mass <= 4.0 and hidden.ground_friction == 0.5
    recorded = ranges_dict(path)
    assert recorded["file"] == path and recorded["ranges"]["mass"] == (1.5, 4.0)


def test_the_file_s_physics_reaches_the_push(tmp_path):
    """The same turning push with a slippery and with a grippy bumper ends over a
    centimetre apart (with a grippy one the object turns with the robot)."""
    worlds = [
        World.from_object(
            "training_cube",
            world=write(tmp_path, f"hidden: {{bumper_friction: {mu}}}\n", f"{i}.yaml"),
        )
        for i, mu in enumerate((0.05, 1.0))
    ]
    obj = make_pose([1.0, 0.0, 0.1], quat_from_yaw(0.3))
    start = robot_pose_for_contact(obj, contact_faces(worlds[0].spec)[2], "front", offset=0.05)
    finals = [
        w.push(start, obj, (0.1, 0.35), 3.0, hidden=w.sample_hidden(3)).object_poses[-1]
        for w in worlds
    ]
    assert np.linalg.norm(finals[0][:2] - finals[1][:2]) > 0.01


def test_a_nominal_camera_keeps_the_default_mount(tmp_path):
    fixed = World.from_object(
        "training_cube", world=write(tmp_path, "camera: nominal\n", "a.yaml")
    )
    moving = World.from_object("training_cube", world=write(tmp_path, "views: {}\n", "b.yaml"))
    for world in (fixed, moving):
        take_shot(
            world, object_pose_on_ground(world, 1.0, 0.0, 0.2), 0.0, np.random.default_rng(1)
        )
    assert fixed.mount == CameraMount() and fixed.noise.scale == 1.0
    assert moving.mount != CameraMount() and moving.noise == PERTURBED_NOISE


def test_an_edited_world_file_is_read_again(tmp_path):
    path = write(tmp_path, "hidden: {mass: 1.0}\n")
    assert resolve_world(path).ranges.mass == (1.0, 1.0)
    write(tmp_path, "hidden: {mass: 2.0}\n")
    assert resolve_world(path).ranges.mass == (2.0, 2.0)


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("hidden: {mass: [2, 1]}", "low <= high"),
        ("hidden: {mas: 1}", "unknown key 'mas'; known: mass"),
        ("hidden: {mass: heavy}", "must be a number or \\[low, high\\]"),
        ("hidden: {ground_friction: [0, 0.3]}", "must be positive"),
        ("hidden: {time_constant: [0.001, 0.02]}", "twice the physics step"),
        ("hidden: {dmax: [0.9, 1.2]}", "must lie in \\(0, 1\\)"),
        ("views: {height: [0.01, 0.5]}", "views.height must lie within"),
        ("noise: {scale: -1}", "must be >= 0"),
        ("camera: thermal", "camera must be perturbed or nominal"),
        ("gravity: 3", "unknown key\\(s\\) gravity"),
        ("- 1\n- 2", "must be a mapping"),
        ("hidden: [1, 2", "not valid YAML"),
    ],
)
def test_a_bad_world_file_is_refused_with_the_reason(tmp_path, text, reason):
    path = write(tmp_path, text)
    with pytest.raises(SimError, match=reason):
        resolve_world(path)


def test_unknown_worlds_and_missing_files_are_refused(tmp_path):
    with pytest.raises(SimError, match="nominal, perturbed or a world file"):
        resolve_world("mars")
    with pytest.raises(SimError, match="cannot read world file"):
        resolve_world(tmp_path / "missing.yaml")
