"""The query-density training set: contents, format, determinism, worker independence."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from pioneer_push_predictor.experiments import (
    ACTION_SETS,
    CURVED_TRAINING_PLAN,
    SHOT_KEYS,
    TRAINING_PLAN,
    ExperimentError,
    RunOptions,
    load_push_set,
    make_push_set,
    push_set_is_current,
    save_push_set,
    select_pushes,
)
from pioneer_push_predictor.experiments.collect import CollectPlan, collect
from pioneer_push_predictor.geometry import quat_rotate
from pioneer_push_predictor.learning import TURN_LEFT, TURN_RIGHT
from pioneer_push_predictor.robot import Link

MICRO_PLAN = replace(TRAINING_PLAN, contacts_per_link=2, repeats=1)


def test_tiny_set_has_the_papers_structure(tiny_set):
    push_set = load_push_set(tiny_set)
    a = push_set.arrays
    links, counts = np.unique(a["link"], return_counts=True)
    assert dict(zip(links.tolist(), counts.tolist(), strict=True)) == {"front": 12, "side": 8}
    assert set(SHOT_KEYS) <= set(a)
    assert str(a["contact_source"]) == "query_density"
    # Feasible contacts: every push touched the object with its link and moved it.
    assert a["link_touched"].mean() > 0.9
    moved = np.linalg.norm(a["object_end"][:, :2] - a["object_start"][:, :2], axis=1)
    assert np.median(moved) > 0.1
    assert ((a["friction"] >= 0.15) & (a["friction"] <= 0.35)).all()
    # 4 contacts per link, 3 (front) or 2 (side) actions each.
    assert len(np.unique(a["contact_index"])) == 8
    assert set(push_set.contact_link_poses) == {Link.FRONT, Link.SIDE}
    assert len(push_set.features[0]) > 100
    pushes = push_set.training_pushes([0, 15])
    assert pushes[0].link == Link.FRONT and pushes[1].link == Link.SIDE


def test_side_link_turns_towards_its_contact():
    assert TURN_LEFT in ACTION_SETS[Link.SIDE] and TURN_RIGHT not in ACTION_SETS[Link.SIDE]
    assert len(ACTION_SETS[Link.FRONT]) == 3


def test_same_seed_same_set_and_workers_do_not_matter():
    one = make_push_set(MICRO_PLAN, seed=5, options=RunOptions(workers=1)).to_arrays()
    two = make_push_set(MICRO_PLAN, seed=5, options=RunOptions(workers=2)).to_arrays()
    assert list(one) == list(two)
    for key in one:
        np.testing.assert_array_equal(one[key], two[key], err_msg=key)
    other = make_push_set(replace(MICRO_PLAN, links=("front",)), seed=6)
    assert not np.array_equal(other.friction, one["friction"][: len(other)])


def test_select_pushes_spreads_over_links_and_contacts(tiny_set):
    push_set = load_push_set(tiny_set)
    rows = select_pushes(push_set, 8, seed=1)
    a = push_set.arrays
    assert len(rows) == 8
    assert (a["link"][rows] == "front").sum() == 4
    assert len(np.unique(a["contact_index"][rows])) == 8  # one push from each contact
    np.testing.assert_array_equal(rows, select_pushes(push_set, 8, seed=1))
    assert len(select_pushes(push_set, None)) == len(push_set)
    with pytest.raises(ExperimentError, match="at least 1"):
        select_pushes(push_set, 0)


def test_face_middle_dataset_is_refused_for_training(tmp_path):
    path = tmp_path / "faces.npz"
    collect(CollectPlan("training_cube", contacts=1, rollouts=1), seed=0).save(path)
    with pytest.raises(ExperimentError, match="no camera shot"):
        load_push_set(path)
    with pytest.raises(ExperimentError, match="does not exist"):
        load_push_set(tmp_path / "missing.npz")


def test_action_range_set_draws_each_contacts_own_actions(tiny_action_set):
    import json

    from pioneer_push_predictor.learning import ACTION_RANGES

    push_set = load_push_set(tiny_action_set)
    a = push_set.arrays
    links, counts = np.unique(a["link"], return_counts=True)
    assert dict(zip(links.tolist(), counts.tolist(), strict=True)) == {"front": 9, "side": 9}
    pushes = push_set.training_pushes()
    for push in pushes:
        assert ACTION_RANGES[push.link].contains(push.action), push.action
    # Every push its own action (drawn per contact), durations on the control grid.
    assert len({p.action for p in pushes}) == len(pushes)
    assert np.allclose(a["duration"] * 500, np.round(a["duration"] * 500))
    assert a["link_touched"].mean() > 0.8
    plan = json.loads(tiny_action_set.with_suffix(".json").read_text())["plan"]
    assert plan["actions_per_contact"] == 3


def test_action_lists_must_match_the_contacts():
    from pioneer_push_predictor.experiments import simulate_pushes
    from pioneer_push_predictor.sim import World, load_object

    world = World(load_object("training_cube"), (0.15, 0.35))
    contacts = {Link.FRONT: np.zeros((2, 7))}
    with pytest.raises(ExperimentError, match="1 action lists for the front link's 2 contacts"):
        simulate_pushes(world, 0, None, contacts, 1, contact_actions={Link.FRONT: [[TURN_LEFT]]})


def test_action_bounds_keep_each_side_links_turning_direction():
    from pioneer_push_predictor.learning import ACTION_RANGES, LearningError

    plan = replace(TRAINING_PLAN, links=("front", "side", "side_right"))
    bounded = plan.with_action_bounds(turn_rate=(-0.2, 0.3), duration=(2.0, 3.0))
    turns = {name: r.turn_rate for name, r in bounded.action_ranges.items()}
    assert turns == {"front": (-0.2, 0.3), "side": (0.0, 0.3), "side_right": (-0.2, 0.0)}
    assert all(r.duration == (2.0, 3.0) for r in bounded.action_ranges.values())
    assert bounded.action_range(Link.FRONT).speed == ACTION_RANGES[Link.FRONT].speed
    assert plan.with_action_bounds().action_ranges == {
        name: ACTION_RANGES[Link(name)] for name in plan.links
    }
    with pytest.raises(LearningError, match="speed range"):
        plan.with_action_bounds(speed=(0.3, 0.1))


def _offsets(push_set) -> np.ndarray:
    """Each push's object centre from its link's centre line (m, across the push)."""
    a = push_set.arrays
    out = []
    for link_pose, start in zip(push_set.shots.link_pose, a["object_start"], strict=True):
        along = quat_rotate(link_pose[3:], np.array([1.0, 0.0, 0.0]))[:2]
        across = np.array([-along[1], along[0]]) / np.linalg.norm(along)
        out.append((start[:2] - link_pose[:2]) @ across)
    return np.asarray(out)


def test_the_curved_set_is_pushed_where_the_cubes_query_density_puts_the_link(tmp_path):
    micro = replace(CURVED_TRAINING_PLAN, contacts_per_link=8, repeats=1, links=("front",))
    own = replace(micro, query_object=None)
    sets = {}
    for name, plan in (("cube", micro), ("own", own)):
        path = tmp_path / f"{name}.npz"
        save_push_set(make_push_set(plan, seed=3), path, plan, 3)
        sets[name] = load_push_set(path)
        assert push_set_is_current(path, plan, 3)
        assert not push_set_is_current(path, plan, 4)
    # The cylinder's own contact model keeps the link on the centre line; the cube's,
    # which draws the queries, does not.
    assert np.abs(_offsets(sets["own"])).max() < 0.02
    assert np.abs(_offsets(sets["cube"])).max() > 0.04
    # Both sets keep the cylinder's contact models (its full-contact link poses).
    for link, pose in sets["own"].contact_link_poses.items():
        np.testing.assert_allclose(sets["cube"].contact_link_poses[link], pose)
    assert not push_set_is_current(tmp_path / "cube.npz", own, 3)
    assert not push_set_is_current(tmp_path / "missing.npz", micro, 3)
