"""The perturbed world's hidden physics, in real MuJoCo."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pioneer_push_predictor.camera import DepthNoise
from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
from pioneer_push_predictor.sim import World, contact_faces, robot_pose_for_contact
from pioneer_push_predictor.sim.errors import SimError
from pioneer_push_predictor.sim.hidden import (
    PERTURBED_RANGES,
    PERTURBED_VIEWS,
    HiddenParams,
    WorldKind,
    parse_world,
    ranges_dict,
)

T = 4.0


@pytest.fixture(scope="module")
def setup():
    world = World.from_object("training_cube", world="perturbed")
    obj = make_pose([1.0, 0.0, 0.1], quat_from_yaw(0.3))
    start = robot_pose_for_contact(obj, contact_faces(world.spec)[2], "front", offset=0.05)
    return world, obj, start


def test_parse_world_names_the_choices():
    assert parse_world("perturbed") is WorldKind.PERTURBED
    with pytest.raises(SimError, match="nominal, perturbed"):
        parse_world("mars")


def test_samples_stay_in_their_ranges():
    r = PERTURBED_RANGES
    for seed in range(200):
        h = r.sample(0.2, seed)
        assert r.mass[0] <= h.mass <= r.mass[1]
        assert np.hypot(*h.com_offset[:2]) <= r.com_horizontal + 1e-12
        assert abs(h.com_offset[2]) <= r.com_vertical + 1e-12
        assert r.ground_friction[0] <= h.ground_friction <= r.ground_friction[1]
        assert r.bumper_friction[0] <= h.bumper_friction <= r.bumper_friction[1]
        assert r.time_constant[0] <= h.solref[0] <= r.time_constant[1]
        assert h.solimp[0] <= h.solimp[1]


def test_com_offset_is_clipped_inside_a_low_object():
    h = [PERTURBED_RANGES.sample(0.05, s) for s in range(100)]
    assert max(abs(x.com_offset[2]) for x in h) <= 0.005 + 1e-12


def test_nominal_hidden_physics_equals_a_plain_friction(setup):
    _, obj, start = setup
    world = World.from_object("training_cube")
    a = world.push(start, obj, (0.1, 0.17), T, friction=0.3)
    b = world.push(start, obj, (0.1, 0.17), T, hidden=HiddenParams.nominal(0.3))
    np.testing.assert_array_equal(a.object_poses, b.object_poses)


def test_every_drawn_physics_is_stable_also_heavy(setup):
    world, obj, start = setup
    for seed in range(12):
        h = dataclasses.replace(world.sample_hidden(seed), mass=1.5)
        res = world.push(start, obj, (0.1, 0.0), T, hidden=h)
        assert res.object_poses[-1, 0] > obj[0] + 0.2  # pushed, not exploded


def test_a_centre_of_mass_offset_changes_the_outcome(setup):
    world, obj, start = setup
    h = HiddenParams(0.3, 0.4, 0.5)
    centred = world.push(start, obj, (0.1, 0.0), T, hidden=h).object_poses[-1]
    offset = world.push(
        start, obj, (0.1, 0.0), T, hidden=dataclasses.replace(h, com_offset=(0.0, 0.02, 0.0))
    ).object_poses[-1]
    assert np.linalg.norm(centred[:2] - offset[:2]) > 1e-3


def test_kinect_quantisation_steps_grow_with_depth_squared():
    noise = DepthNoise(disparity_step=0.125)
    z = np.linspace(1.0, 1.1, 2001)
    steps = np.diff(np.unique(noise.quantize(z)))
    expected = 1.05**2 * 0.125 / (575.8 * 0.075)
    assert np.median(steps) == pytest.approx(expected, rel=0.05)
    np.testing.assert_array_equal(DepthNoise().quantize(z), z)


def test_views_keep_the_object_in_range():
    for seed in range(50):
        mount, dist = PERTURBED_VIEWS.sample(seed)
        assert 0.3 <= mount.xyz_rpy[2] <= 0.9
        assert 0.0 < mount.xyz_rpy[4] < np.deg2rad(45.0)
        assert 0.9 <= dist + mount.xyz_rpy[0] <= 1.5


def test_ranges_are_recorded():
    d = ranges_dict("perturbed")
    assert d["ranges"]["bumper_friction"] == (0.2, 0.6)
    assert d["noise"]["scale"] == 2.0
    assert ranges_dict("nominal")["world"] == "nominal"
