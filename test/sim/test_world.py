"""Physics sanity of push rollouts and of the base controller (real MuJoCo)."""

from __future__ import annotations

import numpy as np
import pytest

from pioneer_push_predictor import robot
from pioneer_push_predictor.geometry import make_pose, quat_from_yaw, yaw_from_quat
from pioneer_push_predictor.sim import SimError, World, contact_faces, robot_pose_for_contact

#: Free-space tracking tolerance (within 2 % over 4 s).
TRACKING_TOL = 0.02
V = 0.1
T = 4.0


@pytest.fixture(scope="module")
def cube() -> World:
    return World.from_object("training_cube")


def _ramp_distance(v, t, accel):
    """Distance of a trapezoid start: ramp at ``accel`` to ``v``, then hold until ``t``."""
    return v * t - v**2 / (2 * accel)


def test_robot_drives_the_commanded_distance_in_free_space(cube):
    far = make_pose([10.0, 10.0, 0.0])
    res = cube.push(make_pose([0, 0, 0]), far, [V, 0.0], T, friction=0.25)
    expected = _ramp_distance(V, T, robot.MAX_LINEAR_ACCEL)
    assert res.robot_poses[-1, 0] == pytest.approx(expected, rel=TRACKING_TOL)
    assert abs(res.robot_poses[-1, 1]) < 1e-6
    # steady state: the last second at the commanded speed within 2 %
    speed = np.diff(res.robot_poses[-101:, 0]) / np.diff(res.times[-101:])
    assert np.allclose(speed, V, rtol=TRACKING_TOL)
    assert res.touched == ()


def test_turning_in_place_follows_the_yaw_rate(cube):
    far = make_pose([10.0, 10.0, 0.0])
    w = np.deg2rad(10.0)
    res = cube.push(make_pose([0, 0, 0]), far, [0.0, w], T, friction=0.25)
    expected = _ramp_distance(w, T, robot.MAX_ANGULAR_ACCEL)
    assert yaw_from_quat(res.robot_poses[-1, 3:]) == pytest.approx(expected, rel=TRACKING_TOL)


def test_front_push_moves_the_cube_by_the_distance_minus_the_gap(cube):
    gap = 0.05
    obj = make_pose([1.0, 0.0, 0.0])
    face = contact_faces(cube.spec)[2]  # the -x face, seen from the robot at the origin side
    start = robot_pose_for_contact(obj, face, "front", gap=gap)
    res = cube.push(start, obj, [V, 0.0], T, rng=0)
    moved = res.object_poses[-1, 0] - res.object_poses[0, 0]
    robot_moved = res.robot_poses[-1, 0] - res.robot_poses[0, 0]
    assert moved == pytest.approx(robot_moved - gap, abs=0.01)
    assert abs(res.object_poses[-1, 1]) < 0.01
    assert "link_front" in res.touched and "body" not in res.touched
    assert res.ground_contacts[-1] > 0  # still sliding on the ground, not tipped
    # pushing barely slows the base (heavy, servoed)
    assert robot_moved == pytest.approx(_ramp_distance(V, T, robot.MAX_LINEAR_ACCEL), rel=0.02)


def test_sampled_friction_changes_a_side_link_push(cube):
    obj = make_pose([1.0, 0.0, 0.0], quat_from_yaw(0.2))
    face = contact_faces(cube.spec)[2]
    start = robot_pose_for_contact(obj, face, "side")
    ends = [
        cube.push(start, obj, [V, 0.0], T, friction=mu).object_poses[-1] for mu in (0.15, 0.35)
    ]
    assert np.linalg.norm(ends[0][:2] - ends[1][:2]) > 0.01 or abs(
        yaw_from_quat(ends[0][3:]) - yaw_from_quat(ends[1][3:])
    ) > np.deg2rad(3.0)


def test_friction_is_the_pairs_value(cube):
    cube.set_friction(0.2)
    assert np.allclose(cube.model.pair_friction[:, :2], 0.2)
    assert cube.model.pair_friction.shape[0] == len(cube.robot_geom_names) + 1


def test_same_seed_same_trajectory_and_sampled_friction_in_range(cube):
    obj = make_pose([1.0, 0.0, 0.0])
    start = robot_pose_for_contact(obj, contact_faces(cube.spec)[2], "side")
    a = cube.push(start, obj, [V, np.deg2rad(10)], 2.0, rng=7)
    b = cube.push(start, obj, [V, np.deg2rad(10)], 2.0, rng=7)
    c = cube.push(start, obj, [V, np.deg2rad(10)], 2.0, rng=8)
    assert a.friction == b.friction != c.friction
    assert 0.15 <= a.friction <= 0.35
    np.testing.assert_array_equal(a.object_poses, b.object_poses)
    np.testing.assert_array_equal(a.robot_poses, b.robot_poses)


def test_l_shaped_prism_pushes_as_a_rigid_body():
    world = World.from_object("l_prism")
    obj = make_pose([1.0, 0.0, 0.0])
    face = next(f for f in contact_faces(world.spec) if np.allclose(f.normal, [-1, 0]))
    res = world.push(robot_pose_for_contact(obj, face, "front"), obj, [V, 0.0], T, rng=0)
    assert res.object_poses[-1, 0] - 1.0 > 0.3
    assert res.object_poses[-1, 2] == pytest.approx(0.1, abs=2e-3)  # upright, on the ground


def test_bad_inputs_raise_clear_errors(cube):
    with pytest.raises(SimError, match="non-finite"):
        cube.push(make_pose([np.nan, 0, 0]), make_pose([1, 0, 0]), [V, 0], 1.0)
    with pytest.raises(SimError, match="duration"):
        cube.push(make_pose([0, 0, 0]), make_pose([1, 0, 0]), [V, 0], -1.0)
    with pytest.raises(SimError, match="friction"):
        cube.push(make_pose([0, 0, 0]), make_pose([1, 0, 0]), [V, 0], 1.0, friction=-0.1)
