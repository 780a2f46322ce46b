"""Training from bags: recorded pushes → training pushes, skip reasons, ``train --bags``.

The tiny training set (``tiny_training.TINY_PLAN``, seed 3: 20 pushes of the training cube) is
written into bags with the project's writer, one bag per push (each push starts from the
reset world), with the shot the set was made from regenerated from its seed.
"""

from __future__ import annotations

import json
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from tiny_training import TINY_PLAN, TINY_SEED

from pioneer_push_predictor import robot
from pioneer_push_predictor.bags import BagReader, PushToWrite, write_push_bag
from pioneer_push_predictor.bags.pushes import TWIST_STAMPED, PushTopics, extract_pushes
from pioneer_push_predictor.cli import main
from pioneer_push_predictor.experiments import (
    VALIDATION_PLAN,
    load_push_set,
    make_push_set,
    save_push_set,
)
from pioneer_push_predictor.experiments.shot import SHOT_FRICTION, object_pose_on_ground
from pioneer_push_predictor.features import extract_features
from pioneer_push_predictor.learning import PredictorBudget, PushPredictor, load_model
from pioneer_push_predictor.metrics import predicted_true_poses
from pioneer_push_predictor.sim import World, load_object, viewing_pose
from pioneer_push_predictor.training import (
    SkipReason,
    TrainingError,
    train_from_bags,
    train_from_push_set,
    training_push_from_recorded,
    training_pushes_from_bags,
)
from pioneer_push_predictor.training.bags import PushSkippedError

REPO = Path(__file__).resolve().parents[2]
SEED = TINY_SEED  # the session's tiny_set
LINKS = (robot.Link.FRONT, robot.Link.SIDE)
BUDGET = PredictorBudget(candidates=20, samples_per_candidate=10, iterations=10)
#: Mean final-position error (m) of the bag model may exceed the in-memory model's by this:
#: both see the same clouds, but the features' RANSAC and farthest-point draws differ.
ERROR_TOLERANCE = 0.02


def _shot(world: World):
    """The shot of the tiny set regenerated: cloud, robot pose, camera pose, its generator
    after the cloud (``make_push_set``'s seeding: one child of ``SeedSequence(seed)``)."""
    gen = np.random.default_rng(np.random.SeedSequence(SEED).spawn(1)[0])
    sp = TINY_PLAN.shots[0]
    obj = object_pose_on_ground(world, sp.x, sp.y, sp.yaw)
    world.place(viewing_pose(obj, sp.heading), obj, SHOT_FRICTION)
    return world.depth_cloud(gen), world.robot_pose(), world.camera_pose(), gen


@pytest.fixture(scope="module")
def bag_set(tiny_set, tmp_path_factory):
    """``(push set, folder of 20 bags, the shot's cloud, camera pose)``."""
    push_set = load_push_set(tiny_set)
    world = World(load_object(TINY_PLAN.obj), tuple(TINY_PLAN.friction_range))
    cloud, robot_pose, camera, gen = _shot(world)
    again = extract_features(cloud, camera, rng=gen)
    np.testing.assert_array_equal(again.poses, push_set.features[0].poses)  # the same shot
    a = push_set.arrays
    root = tmp_path_factory.mktemp("bags")
    for i in range(len(push_set)):
        push = PushToWrite(
            cloud, robot_pose, a["robot_start"][i], a["twist"][i], float(a["duration"][i]),
            a["robot_end"][i], a["object_start"][i], a["object_end"][i],
        )  # fmt: skip
        write_push_bag(root / f"push_{i:03d}", [push])
    return push_set, root, cloud, camera


def test_bag_pushes_are_the_pushes_in_memory(bag_set):
    push_set, root, cloud, camera = bag_set
    found = training_pushes_from_bags([root], links=LINKS, seed=0)
    assert len(found.pushes) == len(push_set) and not found.skipped
    memory = push_set.training_pushes()
    for b, ((bag, index), push) in enumerate(zip(found.used, found.pushes, strict=True)):
        assert Path(bag).name == f"push_{b:03d}" and index == 0
        m = memory[b]
        assert push.link == m.link  # the nearest link is the one that pushed
        assert push.action == m.action  # 40 commands at 10 Hz: 4 s
        np.testing.assert_allclose(push.link_pose, m.link_pose, atol=1e-12)
        np.testing.assert_array_equal(push.object_start, m.object_start)
        np.testing.assert_array_equal(push.object_end, m.object_end)
        assert np.isnan(push.friction)
        if b % 4:
            continue  # features of every 4th: the same cloud and camera (odom ∘ mount)
        ref = extract_features(cloud, camera, rng=np.random.default_rng([0, b, 0]))
        np.testing.assert_allclose(push.features.poses, ref.poses, atol=1e-9)
        np.testing.assert_allclose(push.features.object_pose, ref.object_pose, atol=1e-9)


def test_model_from_bags_predicts_as_well_as_from_memory(bag_set, tmp_path_factory):
    push_set, root, _cloud, _camera = bag_set
    base = train_from_push_set(push_set, None, 0)
    found = training_pushes_from_bags([root], links=LINKS, seed=0)
    from_bags = train_from_bags(base, found.pushes, seed=0)
    from_memory = train_from_bags(base, push_set.training_pushes(), seed=0)
    # Same kernels' actions and counts; both use every push's environment frames.
    assert [(m.link, m.action, m.kind, len(m)) for m in from_bags.motion_models] == [
        (m.link, m.action, m.kind, len(m)) for m in from_memory.motion_models
    ]
    assert from_bags.info["environment_pushes"] == len(push_set)
    plan = replace(
        VALIDATION_PLAN, shots=VALIDATION_PLAN.shots[:1], contacts_per_link=1, repeats=1
    )
    path = tmp_path_factory.mktemp("test") / "test.npz"
    save_push_set(make_push_set(plan, seed=7), path, plan, 7)
    errors = {"bags": [], "memory": []}
    for push in load_push_set(path).training_pushes():
        for name, model in (("bags", from_bags), ("memory", from_memory)):
            pred = PushPredictor(model, BUDGET).predict(
                push.features, push.action, link=push.link, link_pose=push.link_pose, rng=0
            )
            final = predicted_true_poses(pred, push.object_start)[0]
            errors[name].append(float(np.linalg.norm(final[:2] - push.object_end[:2])))
    mean = {k: float(np.mean(v)) for k, v in errors.items()}
    print(f"mean final-position error (m): {mean}")
    assert mean["bags"] <= mean["memory"] + ERROR_TOLERANCE


def _recorded(root: Path):
    with BagReader(root / "push_000") as reader:
        return extract_pushes(reader)[0]


def test_every_skip_reason(bag_set):
    _push_set, root, _cloud, _camera = bag_set
    push = _recorded(root)
    assert training_push_from_recorded(push, links=LINKS).link == robot.Link.FRONT
    blind = push.shot_before._replace(points=np.full_like(push.shot_before.points, np.nan))
    cases = {
        SkipReason.NO_SHOT: (replace(push, shot_before=None), {}),
        SkipReason.NO_ODOMETRY: (replace(push, robot_start=None), {}),
        SkipReason.OBJECT_NOT_FOUND: (replace(push, shot_before=blind), {}),
        SkipReason.LINK_NOT_TOUCHING: (replace(push, robot_start=_behind(push.robot_start)), {}),
        SkipReason.NO_OBJECT_AFTER: (replace(push, object_after=None), {}),
        SkipReason.NO_CONTACT_MODEL: (push, {"link": "side_right"}),
    }
    for reason, (bad, kwargs) in cases.items():
        with pytest.raises(PushSkippedError, match=re.escape(reason.value)) as info:
            training_push_from_recorded(bad, links=LINKS, **kwargs)
        assert info.value.reason is reason


def _behind(pose: np.ndarray, distance: float = 0.3) -> np.ndarray:
    """``pose`` moved ``distance`` m backwards along its heading."""
    from pioneer_push_predictor.geometry import compose, make_pose

    return compose(pose, make_pose([-distance, 0.0, 0.0]))


def test_bad_bags_fail_with_a_clear_error(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(TrainingError, match=r"neither a bag .* nor a folder of bags"):
        training_pushes_from_bags([tmp_path / "empty"])
    with pytest.raises(TrainingError, match="does not exist"):
        training_pushes_from_bags([tmp_path / "none"])
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "metadata.yaml").write_text("not: a bag\n", encoding="utf-8")
    with pytest.raises(TrainingError, match=r"cannot train from bag .*broken"):
        training_pushes_from_bags([broken])
    assert main(["train", "--bags", str(broken), "--out", str(tmp_path / "m.npz")]) == 1
    base = load_model(REPO / "pioneer_push_predictor/data/models/default.npz")
    with pytest.raises(TrainingError, match="no usable pushes"):
        train_from_bags(base, [])


def test_train_bags_on_the_shipped_sample_bags(tmp_path, capsys):
    out = tmp_path / "from_bags.npz"
    assert main(["train", "--bags", str(REPO / "bags"), "--out", str(out)]) == 0
    captured = capsys.readouterr()
    assert "cylinder_side_push push 0: no link touches the object" in captured.err
    report = json.loads(out.with_suffix(".json").read_text())
    assert report["pushes_found"] == 2 and report["pushes_used"] == 1
    assert report["skipped_by_reason"] == {"link_not_touching": 1}
    assert report["used_by_link_and_action"] == {"front: vx=0.1 m/s, wz=0 deg/s, 4 s": 1}
    assert len(report["bags"]) == 2 and report["base_model"].endswith("default.npz")
    model = load_model(out)
    assert model.info["train_pushes"] == 1
    # The camera saw only the cuboid's top from the contact pose: robot–object model only.
    assert [m.kind for m in model.motion_models] == ["robot"]
    assert model.info["environment_pushes"] == 0


# --- a robot's conventions: TwistStamped commands, odometry on /pose ---------------

STAMPED_PUSHES = 4


@pytest.fixture(scope="module")
def stamped_root(bag_set, tmp_path_factory):
    """The first pushes of ``bag_set`` again, as a Jazzy robot records them: ``cmd_vel`` as
    ``TwistStamped`` and odometry on ``/pose`` (p2os-derived drivers, the RosAria port)."""
    push_set, plain_root, cloud, _camera = bag_set
    shot_pose = _recorded(plain_root).shot_before.robot_pose  # the robot where it took the shot
    a = push_set.arrays
    root = tmp_path_factory.mktemp("stamped")
    topics = PushTopics(odom="/pose")
    for i in range(STAMPED_PUSHES):
        push = PushToWrite(
            cloud, shot_pose, a["robot_start"][i], a["twist"][i],
            float(a["duration"][i]), a["robot_end"][i], a["object_start"][i], a["object_end"][i],
        )  # fmt: skip
        write_push_bag(root / f"push_{i:03d}", [push], topics, cmd_vel_type=TWIST_STAMPED)
    return root


def test_twist_stamped_bags_train_like_twist_bags(bag_set, stamped_root):
    _push_set, root, _cloud, _camera = bag_set
    with BagReader(stamped_root / "push_000") as reader:
        assert reader.info.topic("/cmd_vel").msgtype == TWIST_STAMPED
    plain = training_pushes_from_bags([root], links=LINKS, seed=0)
    stamped = training_pushes_from_bags(
        [stamped_root], links=LINKS, seed=0, topics=PushTopics(odom="/pose")
    )
    assert len(stamped.pushes) == STAMPED_PUSHES and not stamped.skipped
    for a, b in zip(plain.pushes[:STAMPED_PUSHES], stamped.pushes, strict=True):
        assert (a.link, a.action) == (b.link, b.action)
        np.testing.assert_allclose(a.link_pose, b.link_pose, atol=1e-12)
        np.testing.assert_array_equal(a.object_start, b.object_start)
        np.testing.assert_array_equal(a.object_end, b.object_end)
        np.testing.assert_array_equal(a.features.poses, b.features.poses)


def test_a_missing_odometry_topic_names_the_one_the_bag_has(stamped_root):
    found = training_pushes_from_bags([stamped_root / "push_000"], links=LINKS)
    (skip,) = found.skipped
    assert skip.reason is SkipReason.NO_ODOMETRY
    assert skip.detail == "the bag has no /odom; it has /pose: choose that as the odometry topic"


def test_train_bags_command_with_a_single_file_and_topic_options(stamped_root, tmp_path, capsys):
    (mcap,) = (stamped_root / "push_000").glob("*.mcap")
    single = tmp_path / "push.mcap"
    single.write_bytes(mcap.read_bytes())
    out = tmp_path / "m.npz"
    assert main(["train", "--bags", str(single), "--out", str(out), "--odom-topic", "pose"]) == 0
    report = json.loads(out.with_suffix(".json").read_text())
    assert report["pushes_used"] == 1 and report["bags"] == {str(single): 1}
    capsys.readouterr()
    # Without --odom-topic: every push is printed with its reason, and exit code 1.
    assert main(["train", "--bags", str(single), "--out", str(tmp_path / "n.npz")]) == 1
    err = capsys.readouterr().err.splitlines()
    lines = [line for line in err if line.startswith(("skipped", "error", "warning"))]
    assert lines == [
        f"skipped {single} push 0: no odometry pose at the start or at the shot: the bag has "
        "no /odom; it has /pose: choose that as the odometry topic",
        "error: none of the 1 pushes found in 1 bag(s) is usable (reasons above)",
    ]


def test_train_bags_prints_every_skipped_push_when_none_is_usable(tmp_path, capsys):
    bag = REPO / "bags" / "cylinder_side_push"
    assert main(["train", "--bags", str(bag), "--out", str(tmp_path / "m.npz")]) == 1
    err = capsys.readouterr().err
    assert re.search(
        r"skipped .*cylinder_side_push push 0: no link touches the object at the start: the "
        r"\w+ link is 0\.\d+ m from the object \(at most 0\.03 m\)",
        err,
    ), err
    assert "error: none of the 1 pushes found in 1 bag(s) is usable (reasons above)" in err
    assert not (tmp_path / "m.npz").exists()


def test_bags_of_any_twist_and_duration_train_an_action_conditioned_model(
    tiny_action_set, tiny_set, tmp_path
):
    """Pushes recorded with their own twist and duration each: the bag model answers any
    action inside the range they span, and refuses one outside it."""
    from pioneer_push_predictor.learning import (
        Action,
        ActionRange,
        LearningError,
        action_models,
        find_motion_model,
    )

    push_set = load_push_set(tiny_action_set)
    world = World(load_object(TINY_PLAN.obj), tuple(TINY_PLAN.friction_range))
    cloud, robot_pose, _camera, _gen = _shot(world)  # the same cube pose and seed
    a = push_set.arrays
    for i in range(len(push_set)):
        push = PushToWrite(
            cloud, robot_pose, a["robot_start"][i], a["twist"][i], float(a["duration"][i]),
            a["robot_end"][i], a["object_start"][i], a["object_end"][i],
        )  # fmt: skip
        write_push_bag(tmp_path / f"push_{i:03d}", [push])
    found = training_pushes_from_bags([tmp_path], links=LINKS, seed=0)
    assert len(found.pushes) == len(push_set) and not found.skipped
    memory = push_set.training_pushes()
    for recorded, m in zip(found.pushes, memory, strict=True):
        np.testing.assert_allclose(recorded.action[:2], m.action[:2], atol=1e-12)
        assert abs(recorded.action.duration - m.action.duration) < 0.1 + 1e-9
    base = train_from_push_set(load_push_set(tiny_set), None, 0)
    model = train_from_bags(base, found.pushes, seed=0)
    added = action_models(model.motion_models)
    assert len(added) == 4
    front = next(m for m in added if m.link is robot.Link.FRONT and m.kind == "robot")
    spanned = ActionRange.of_actions([p.action for p in found.pushes if p.link is front.link])
    assert front.action_range == spanned
    inside = Action(*np.mean(np.array(front.actions), axis=0))
    assert find_motion_model(model.motion_models, front.link, inside, "robot").model is front
    with pytest.raises(LearningError, match="outside the trained range"):
        find_motion_model(model.motion_models, front.link, Action(0.3, 0.0, 6.0), "robot")
    assert model.info["action_models"]["train_pushes"] == len(push_set)
