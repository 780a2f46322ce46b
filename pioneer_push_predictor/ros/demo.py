"""The demo (``pioneer-push demo``): the whole node chain on objects it never saw.

:func:`run_demo` starts ``fake_pioneer_driver`` (camera only on resets), ``pointcloud_node``,
``predictor_node`` and ``push_executor`` as ``pioneer-push bringup`` does
(:mod:`pioneer_push_predictor.ros.processes`), then for each object and action:

1. ``/fake_pioneer/reset`` places the object (seeded yaw) in front of the robot; the driver
   publishes a fresh depth shot, ``pointcloud_node`` turns it into ``/surface_features``;
2. ``/predict_push`` (best link over both, RO+3OE by default) answers with the contact, the
   base pose to start from and the predicted final object poses;
3. the push is executed by ``push_executor``'s ``execute_push`` action: the robot is
   placed at the returned start pose (the object stays where it is) and the twist is sent
   on ``/cmd_vel`` at 20 Hz for the duration; the result holds the object's true start and
   final poses (``/object/ground_truth``);
4. the paper's baseline is computed for the same push from the true initial pose.

Each push is scored (:class:`~pioneer_push_predictor.evaluation.push_outcome.PushOutcome`:
``d_lin``, ``d_ang``, ``d_norm`` of :mod:`pioneer_push_predictor.metrics`) and drawn
(:func:`~pioneer_push_predictor.evaluation.plots.draw_push`). The answer's
``predicted_motions`` (the object's rigid motion) are applied to the object's true initial
pose. Refusals are told apart by the answer's ``status``, never by its text. A refused push
is tried once more with a new camera shot, then skipped. A push that ``push_executor``
stopped because odometry fell silent (its watchdog; on a busy machine the simulated
driver can stall for half a second) is run once more from a fresh reset, then the demo
fails with the executor's message.
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import rclpy
from pioneer_push_predictor_interfaces.action import ExecutePush

from pioneer_push_predictor.evaluation.plots import draw_push
from pioneer_push_predictor.evaluation.push_outcome import PushOutcome, parse_action_name
from pioneer_push_predictor.geometry import compose, make_pose, quat_from_yaw
from pioneer_push_predictor.learning import Action, BaselinePredictor
from pioneer_push_predictor.robot import Link
from pioneer_push_predictor.ros.client import ChainClient, Service, Stream, predict_request
from pioneer_push_predictor.ros.errors import DemoError, NoAnswerError, RefusedError
from pioneer_push_predictor.ros.processes import Child, exited, start_chain, stop_chain
from pioneer_push_predictor.sim import DEFAULT_FRICTION_RANGE, ObjectSpec, viewing_pose

DEFAULT_ACTIONS = ("straight", "left")
#: How far in front of the robot's origin the object is placed (m).
OBJECT_DISTANCE = 1.2
STARTUP_TIMEOUT_S = 60.0
#: Camera shots tried per placement, and how long each may take to become features (s).
SHOT_ATTEMPTS = 3
SHOT_WAIT_S = 5.0
#: Longest wait for one answer of a node (s).
STEP_TIMEOUT_S = 30.0
#: Camera shots (each with its own noise) tried per push before a refusal skips it.
PUSH_ATTEMPTS = 2
#: Pushes stopped by ``push_executor``'s odometry watchdog that are run again (each from a
#: fresh reset) before the demo gives up.
STALL_RETRIES = 1
BUSY_HINT = "the machine was too busy for the simulated driver to keep publishing odometry"
#: Seconds each stop signal may take when the chain is stopped.
STOP_GRACE_S = 5.0


@dataclass(frozen=True)
class DemoSettings:
    """What to run: model file, objects (loaded), push names (``NAMED_ACTIONS`` or
    ``V:W_DEG:T``), seed of poses, friction and noise, environment experts (0 = RO,
    3 = RO+3OE), the predictor node's predictor ("" = RO+kOE), the driver's world
    (nominal | perturbed), the folder for pictures, ``summary.json`` and ``nodes.log``."""

    model: Path
    objects: tuple[ObjectSpec, ...]
    out: Path
    seed: int = 0
    actions: tuple[str, ...] = DEFAULT_ACTIONS
    env_contacts: int = 3
    predictor: str = ""
    world: str = "nominal"

    @property
    def log_path(self) -> Path:
        return self.out / "nodes.log"


def run_demo(settings: DemoSettings, say: Callable[[str], None]) -> list[PushOutcome]:
    """Run the demo (module docstring); ``say`` gets the progress lines. The scored pushes,
    each drawn into ``settings.out``; raises :class:`~pioneer_push_predictor.ros.errors.RosError`
    (a ``DemoError`` when it cannot go on)."""
    from pioneer_push_predictor.config import config_files

    settings.out.mkdir(parents=True, exist_ok=True)
    domain = os.environ.get("ROS_DOMAIN_ID", "0")
    say(f"starting the node chain on ROS_DOMAIN_ID {domain} (model {settings.model})")
    say(f"node logs: {settings.log_path}")
    rclpy.init(args=["--ros-args"])
    try:
        with ChainClient(
            name="pioneer_push_demo", streams=(Stream.FEATURES, Stream.GROUND_TRUTH),
            timeout=STEP_TIMEOUT_S,
        ) as client:  # fmt: skip
            if client.chain_running():
                msg = (
                    f"a node chain is already running on ROS_DOMAIN_ID {domain} (/predict_push "
                    "or /fake_pioneer/reset answers): stop it, or run the demo with another "
                    "ROS_DOMAIN_ID"
                )
                raise DemoError(msg)
            with settings.log_path.open("w") as log:
                node_args = {
                    "fake_pioneer_driver": {"camera_rate": "0.0", "odom_rate": "50.0",
                                            "object": str(settings.objects[0].source),
                                            "world": settings.world},
                    "predictor_node": {"seed": str(settings.seed)},
                }  # fmt: skip
                children = start_chain(
                    config_files(), model=settings.model, node_args=node_args, output=log
                )
                try:
                    client.wait_for_servers(
                        (Service.RESET, Service.PREDICT, Service.EXECUTE),
                        STARTUP_TIMEOUT_S,
                        check=lambda: _check_alive(children),
                    )
                    try:
                        outcomes = _pushes(settings, client, say, lambda: _dead_children(children))
                    except DemoError as err:
                        raise DemoError(f"{err}{_dead_children(children)}") from err
                    if not outcomes:
                        msg = "the predictor refused every push (see the lines above)"
                        raise DemoError(msg)
                    return outcomes
                finally:
                    say("stopping the node chain")
                    stop_chain(children, grace=STOP_GRACE_S)
    finally:
        rclpy.utilities.try_shutdown()


def demo_summary(settings: DemoSettings, outcomes: list[PushOutcome]) -> dict:
    """``summary.json``'s content: the settings, every push, the mean ``d_norm``."""
    return {
        "model": str(settings.model),
        "seed": settings.seed,
        "env_contacts": settings.env_contacts,
        "domain_id": os.environ.get("ROS_DOMAIN_ID", "0"),
        "pushes": [asdict(o) for o in outcomes],
        "mean_d_norm": {
            "ours": float(np.mean([o.ours["d_norm"] for o in outcomes])),
            "baseline": float(np.mean([o.base["d_norm"] for o in outcomes])),
        },
    }


def write_summary(settings: DemoSettings, summary: dict) -> Path:
    """Write ``summary`` to ``settings.out``/summary.json; returns the path."""
    path = settings.out / "summary.json"
    path.write_text(json.dumps(summary, indent=2) + "\n")
    return path


def _dead_children(children: list[Child]) -> str:
    """``"; fake_pioneer_driver exited (signal 9)"`` for the nodes that are gone, else ''."""
    time.sleep(0.5)  # a node that just died is reaped
    dead = []
    for c in exited(children):
        code = c.process.returncode
        dead.append(f"{c.name} exited ({f'signal {-code}' if code < 0 else f'code {code}'})")
    return f"; {', '.join(dead)}" if dead else ""


def _check_alive(children: list[Child]) -> None:
    dead = exited(children)
    if dead:
        msg = f"{', '.join(c.name for c in dead)} exited during start-up"
        raise DemoError(msg)


def _pushes(
    settings: DemoSettings,
    client: ChainClient,
    say: Callable[[str], None],
    dead: Callable[[], str],
) -> list[PushOutcome]:
    """Every push of ``settings``; ``dead()`` names the chain's nodes that exited (or '')."""
    rng = np.random.default_rng(settings.seed)
    outcomes = []
    total = len(settings.objects) * len(settings.actions)
    k = 0
    for spec in settings.objects:
        for action in settings.actions:
            k += 1
            yaw = float(rng.uniform(-np.pi, np.pi))
            friction = float(rng.uniform(*DEFAULT_FRICTION_RANGE))
            seed = int(rng.integers(2**31 - 1))
            object_pose = make_pose([OBJECT_DISTANCE, 0.0, 0.0], quat_from_yaw(yaw))
            view = viewing_pose(object_pose, heading=0.0)
            say(f"[{k}/{total}] {spec.name}, {action} push: placing it at x "
                f"{OBJECT_DISTANCE:.2f} m, yaw {math.degrees(yaw):+.0f}°, friction "
                f"{friction:.2f}; taking a camera shot")  # fmt: skip
            outcome = None
            stalls = 0
            attempt = 0
            while attempt < PUSH_ATTEMPTS:
                attempt += 1
                scene = _Scene(spec, action, object_pose, view, friction, seed + attempt - 1)
                try:
                    outcome = _one_push(settings, client, scene, say)
                    break
                except _StalledError as err:  # the robot was stopped mid-push: once more
                    stalls += 1
                    if dead():  # not a stall: a node died (run_demo says which)
                        raise DemoError(str(err)) from err
                    if stalls > STALL_RETRIES:
                        msg = f"{err} (again, after {STALL_RETRIES} retry): {BUSY_HINT}"
                        raise DemoError(msg) from err
                    say(f"[{k}/{total}] {err}; {BUSY_HINT}: running this push again")
                    attempt -= 1
                except RefusedError as err:  # this push, from this shot: try another shot
                    again = "; a new camera shot" if attempt < PUSH_ATTEMPTS else ""
                    say(f"[{k}/{total}] {err}{again}")
            if outcome is None:
                say(f"[{k}/{total}] skipped")
                continue
            tag = action.replace(":", "_")
            picture = settings.out / f"push_{k:02d}_{spec.name}_{tag}.png"
            outcome = replace(outcome.scored(), picture=str(picture))
            draw_push(outcome, spec.outline(), picture)
            say(f"[{k}/{total}] d_norm ours {outcome.ours['d_norm']:.3f}, baseline "
                f"{outcome.base['d_norm']:.3f}; picture {picture}")  # fmt: skip
            outcomes.append(outcome)
    return outcomes


class _StalledError(DemoError):
    """``push_executor`` stopped the robot mid-push: odometry fell silent."""


@dataclass(frozen=True)
class _Scene:
    """One push's world: the object, the push's name, the object's and the robot's start
    poses (odom), the contact friction and the reset's seed."""

    spec: ObjectSpec
    action_name: str
    object_pose: np.ndarray
    view: np.ndarray
    friction: float
    seed: int


def _one_push(
    settings: DemoSettings, client: ChainClient, scene: _Scene, say: Callable[[str], None]
) -> PushOutcome:
    """One push; raises RefusedError for a refusal worth another camera shot."""
    spec, action_name, object_pose = scene.spec, scene.action_name, scene.object_pose
    view, friction, seed = scene.view, scene.friction, scene.seed
    action: Action = parse_action_name(action_name)
    twist = (action.linear_x, action.angular_z)
    features = None
    for attempt in range(SHOT_ATTEMPTS):
        try:
            stamp = client.reset(str(spec.source), object_pose, view, friction=friction,
                                 seed=seed).stamp  # fmt: skip
        except RefusedError as err:
            raise DemoError(str(err)) from err
        try:
            features = client.features_after(stamp, SHOT_WAIT_S)
            break
        except NoAnswerError:
            # A 5 MB best-effort cloud can be lost on the way; the reset takes a new shot.
            say(f"    no features {SHOT_WAIT_S:g} s after the shot (attempt {attempt + 1} of "
                f"{SHOT_ATTEMPTS}); resetting again")  # fmt: skip
    if features is None:
        msg = (
            f"no surface features of {spec.name} after {SHOT_ATTEMPTS} camera shots: see "
            "pointcloud_node's messages in nodes.log"
        )
        raise DemoError(msg)
    say(f"    {len(features)} surface features; calling /predict_push "
        f"(RO+{settings.env_contacts}OE)")  # fmt: skip
    request = predict_request(twist, action.duration, num_env_contacts=settings.env_contacts,
                              predictor=settings.predictor)  # fmt: skip
    answer = client.predict(request, after=stamp)
    link = Link(answer.link)
    say(f"    {answer.message}; {answer.compute_time * 1000:.0f} ms in the predictor; "
        "executing the push from the returned start pose")  # fmt: skip
    try:
        result = client.execute(twist, action.duration, start_pose=answer.robot_pose)
    except RefusedError as err:
        if err.status == ExecutePush.Result.START_FAILED:
            raise
        if err.status == ExecutePush.Result.ODOM_SILENT:
            raise _StalledError(str(err)) from err
        raise DemoError(str(err)) from err
    if result.object_start is None or result.object_end is None:
        raise DemoError("execute_push saw no /object/ground_truth")
    initial = result.object_start
    predictions = compose(answer.predicted_motions, initial)
    baseline = BaselinePredictor().predict(
        action, link=link, link_pose=answer.link_pose, true_object_pose=initial
    )
    return PushOutcome(
        object=spec.name,
        action=action_name,
        link=link.value,
        friction=friction,
        initial=initial.tolist(),
        truth=result.object_end.tolist(),
        predictions=predictions.tolist(),
        log_likelihoods=[float(v) for v in answer.log_likelihoods],
        baseline=baseline.object_poses[0].tolist(),
        link_pose=answer.link_pose.tolist(),
        robot_pose=answer.robot_pose.tolist(),
        features_xy=features[:, :2].tolist(),
        compute_time=answer.compute_time,
    )
