"""Batched rollouts agree with the world's own push."""

from __future__ import annotations

import numpy as np
import pytest

from pioneer_push_predictor.geometry import make_pose, quat_from_yaw, yaw_from_quat
from pioneer_push_predictor.sim import World, contact_faces, load_object, robot_pose_for_contact
from pioneer_push_predictor.sim.ensemble import PushEnsemble, base_controls, steps_per_control
from pioneer_push_predictor.sim.errors import SimError
from pioneer_push_predictor.sim.hidden import PERTURBED_RANGES, HiddenParams


def _turning_push_of_the_cube():
    """The cube, the base's start against it, and the world's own outcome of a turning push
    (0.1 m/s, 0.17 rad/s, 4 s) at friction 0.25."""
    spec = load_object("training_cube")
    obj = make_pose([1.0, 0.0, spec.rest_height], quat_from_yaw(0.3))
    start = robot_pose_for_contact(obj, contact_faces(spec)[2], "front", offset=-0.03)
    truth = World(spec).push(start, obj, (0.1, 0.17), 4.0, friction=0.25).object_poses[-1]
    return spec, obj, start, truth


def test_ensemble_matches_the_world_and_batches_match_singles():
    spec, obj, start, truth = _turning_push_of_the_cube()
    ensemble = PushEnsemble(spec, 0.005)
    hidden = [HiddenParams.nominal(0.25)] + [PERTURBED_RANGES.sample(0.2, s) for s in range(3)]
    batch = ensemble.run(start, obj, (0.1, 0.17), 4.0, hidden)
    assert batch.stable.all()
    assert np.linalg.norm(batch.final_poses[0, :2] - truth[:2]) < 0.003
    assert abs(yaw_from_quat(batch.final_poses[0, 3:]) - yaw_from_quat(truth[3:])) < 0.01
    single = ensemble.run(start, obj, (0.1, 0.17), 4.0, hidden[2:3])
    np.testing.assert_allclose(single.final_poses[0], batch.final_poses[2], atol=1e-9)
    # Reused member models and more threads change nothing: the same rollouts again, and
    # on two threads, in another order of members.
    again = ensemble.run(start, obj, (0.1, 0.17), 4.0, hidden[::-1], threads=2)
    np.testing.assert_array_equal(again.final_poses[::-1], batch.final_poses)


def test_ensemble_refuses_zero_threads():
    spec = load_object("training_cube")
    obj = make_pose([1.0, 0.0, spec.rest_height], quat_from_yaw(0.0))
    start = robot_pose_for_contact(obj, contact_faces(spec)[2], "front", offset=-0.03)
    with pytest.raises(SimError, match="threads >= 1"):
        PushEnsemble(spec).run(
            start, obj, (0.1, 0.0), 1.0, [HiddenParams.nominal(0.25)], threads=0
        )


def test_a_step_longer_than_the_control_step_keeps_the_bases_travel():
    # 2.37 s is an odd number of 10 ms control steps: the last 20 ms physics step is half
    # past the push's end and carries half the command, so the distance stays the same.
    fine = base_controls((0.2, 0.3), 2.37, 0.4, 0.01)
    coarse = base_controls((0.2, 0.3), 2.37, 0.4, 0.02)
    assert (len(fine), len(coarse)) == (237, 119)
    np.testing.assert_allclose(coarse[:, :2].sum(axis=0) * 0.02, fine[:, :2].sum(axis=0) * 0.01)
    np.testing.assert_allclose(coarse[-1], 0.5 * fine[-1])
    assert len(base_controls((0.2, 0.3), 2.37, 0.4, 0.005)) == 474


@pytest.mark.parametrize("step", [0.003, 0.015, 0.0, -0.01, float("nan")])
def test_ensemble_refuses_a_step_the_base_commands_cannot_follow(step):
    with pytest.raises(SimError, match="time step"):
        steps_per_control(step)


@pytest.mark.parametrize(("step", "tol_m", "tol_deg"), [(0.01, 0.01, 4.0), (0.02, 0.005, 2.0)])
def test_coarser_steps_follow_the_world(step, tol_m, tol_deg):
    # Measured: the 10 ms step 7.8 mm / 3.5°, the 20 ms step 0.5 mm / 0.5° off this push.
    spec, obj, start, truth = _turning_push_of_the_cube()
    final = (
        PushEnsemble(spec, step)
        .run(start, obj, (0.1, 0.17), 4.0, [HiddenParams.nominal(0.25)])
        .final_poses[0]
    )
    assert np.linalg.norm(final[:2] - truth[:2]) < tol_m
    assert abs(yaw_from_quat(final[3:]) - yaw_from_quat(truth[3:])) < np.deg2rad(tol_deg)
