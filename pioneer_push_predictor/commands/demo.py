"""``pioneer-push demo``: the main job — the whole node chain on objects it never saw.

Starts ``fake_pioneer_driver``, ``pointcloud_node`` and ``predictor_node`` (the shipped
model, or ``--model``) as ``pioneer-push bringup`` does, then for each object and action:

1. ``/fake_pioneer/reset`` places the object (seeded yaw) in front of the robot; the driver
   publishes a fresh depth shot, ``pointcloud_node`` turns it into ``/surface_features``;
2. ``/predict_push`` (best link over both, RO+3OE by default) answers with the contact, the
   base pose to start from and the predicted final object poses;
3. the push is executed by ``push_executor``'s ``execute_push`` action: the robot is
   placed at the returned start pose (the object stays where it is) and the twist is sent
   on ``/cmd_vel`` at 20 Hz for the duration; the result holds the object's true start and
   final poses (``/object/ground_truth``);
4. the paper's baseline (§V-C) is computed for the same push from the true initial pose.

Prints a table of the errors (``d_lin``, ``d_ang = 1 − (q·q')²``,
``d_norm = d_ang/2 + d_lin/(2L)``, ``L = 0.4`` m; :mod:`pioneer_push_predictor.metrics`)
of the best prediction and the baseline, writes one top-view picture per push (as the
paper's Fig. 3) and ``summary.json`` into ``--out``. The answer's ``predicted_motions``
(the object's rigid motion) are applied to the object's true initial pose. Refusals are
told apart by the answer's ``status``, never by its text. Node logs go to
``--out``/nodes.log.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

DEFAULT_OBJECTS = ("rounded_triangular_prism", "cylinder")
ACTIONS_DEG = {"straight": 0.0, "left": 10.0, "right": -10.0}
PUSH_SPEED = 0.1  # m/s (paper)
PUSH_DURATION = 4.0  # s (paper)
#: How far in front of the robot's origin the object is placed (m) and yaw spread (rad).
OBJECT_DISTANCE = 1.2
STARTUP_TIMEOUT_S = 60.0
#: Camera shots tried per placement, and how long each may take to become features (s).
SHOT_ATTEMPTS = 3
SHOT_WAIT_S = 5.0
STEP_TIMEOUT_S = 30.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seed", type=int, default=0, help="seed of poses, friction, noise")
    parser.add_argument("--out", type=Path, default=Path("demo_out"), help="output folder")
    parser.add_argument(
        "--objects", nargs="+", default=list(DEFAULT_OBJECTS), metavar="OBJECT",
        help="library names or object files (default: the rounded triangular prism and the "
        "cylinder, neither seen in training)",
    )  # fmt: skip
    parser.add_argument(
        "--actions", nargs="+", default=["straight", "left"], choices=list(ACTIONS_DEG),
        help="pushes per object: straight (0.1 m/s, 4 s), left/right (±10°/s)",
    )  # fmt: skip
    parser.add_argument(
        "--env-contacts", type=int, default=3, help="environment experts (0 = RO, 3 = RO+3OE)"
    )
    parser.add_argument("--model", type=Path, help="model file (default: the shipped model)")
    parser.add_argument("--json", action="store_true", help="print summary.json, not a table")
    parser.add_argument(
        "--predictor", default="",
        help="the predictor node's predictor by name (e.g. physics, hybrid; default: RO+kOE "
        "with --env-contacts)",
    )  # fmt: skip
    parser.add_argument(
        "--world", choices=("nominal", "perturbed"), default="nominal",
        help="the fake driver's hidden physics (perturbed: per-reset mass, centre of mass, "
        "frictions, softness; noisier, quantised camera)",
    )  # fmt: skip


# ------------------------------------------------------------------ pure part


def pose_errors(predicted: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    """The evaluation's errors of one predicted final pose against the true one."""
    from pioneer_push_predictor.metrics import pose_errors as errors

    return {k: float(v[0]) for k, v in errors(truth, predicted)._asdict().items()}


@dataclass
class PushOutcome:
    """One push of the demo; poses ``[x, y, z, qx, qy, qz, qw]`` in odom."""

    object: str
    action: str
    link: str
    friction: float
    initial: list[float]
    truth: list[float]
    predictions: list[list[float]]  # in the true object frame, best first
    log_likelihoods: list[float]
    baseline: list[float]
    link_pose: list[float]
    robot_pose: list[float]
    features_xy: list[list[float]] = field(default_factory=list)
    compute_time: float = 0.0
    ours: dict[str, float] = field(default_factory=dict)
    base: dict[str, float] = field(default_factory=dict)
    picture: str = ""

    def score(self) -> None:
        self.ours = pose_errors(np.asarray(self.predictions[0]), np.asarray(self.truth))
        self.base = pose_errors(np.asarray(self.baseline), np.asarray(self.truth))


def format_table(outcomes: list[PushOutcome]) -> str:
    head = (
        f"{'object':<26}{'push':<10}{'link':<7}"
        f"{'d_lin ours':>11}{'base':>8}{'d_ang ours':>12}{'base':>8}"
        f"{'d_norm ours':>13}{'base':>8}  better"
    )
    lines = [head, "-" * len(head)]
    for o in outcomes:
        lines.append(
            f"{o.object:<26}{o.action:<10}{o.link:<7}"
            f"{o.ours['d_lin']:>11.3f}{o.base['d_lin']:>8.3f}"
            f"{o.ours['d_ang']:>12.4f}{o.base['d_ang']:>8.4f}"
            f"{o.ours['d_norm']:>13.3f}{o.base['d_norm']:>8.3f}  "
            f"{'ours' if o.ours['d_norm'] < o.base['d_norm'] else 'baseline'}"
        )
    if outcomes:
        ours = np.mean([o.ours["d_norm"] for o in outcomes])
        base = np.mean([o.base["d_norm"] for o in outcomes])
        lines.append("-" * len(head))
        lines.append(f"{'mean d_norm':<43}{'':>38}{ours:>13.3f}{base:>8.3f}")
    return "\n".join(lines)


def _outline_world(outline: np.ndarray, pose) -> np.ndarray:
    from pioneer_push_predictor.geometry import pose_to_se2

    x, y, yaw = pose_to_se2(np.asarray(pose, dtype=np.float64))
    c, s = math.cos(yaw), math.sin(yaw)
    pts = outline @ np.array([[c, s], [-s, c]]) + np.array([x, y])
    return np.vstack([pts, pts[:1]])


def draw_push(outcome: PushOutcome, outline: np.ndarray, path: Path) -> Path:
    """Top view as the paper's Fig. 3: initial pose, true final pose, predictions, baseline."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    from pioneer_push_predictor.geometry import pose_to_se2
    from pioneer_push_predictor.robot import BODY_FRONT, BODY_REAR, BODY_SIZE, LINKS, Link

    fig, ax = plt.subplots(figsize=(9.0, 6.0), dpi=110)
    link = Link(outcome.link)
    robot = np.asarray(outcome.robot_pose)
    body = np.array([[BODY_FRONT, -0.5], [BODY_FRONT, 0.5], [-BODY_REAR, 0.5],
                     [-BODY_REAR, -0.5]]) * np.array([1.0, BODY_SIZE[1]])  # fmt: skip
    ax.add_patch(Polygon(_outline_world(body, robot)[:-1], closed=True, fc="#c8d3f0",
                         ec="#5060a0", lw=1.0, label="robot at the start"))  # fmt: skip
    g = LINKS[link]
    plate = np.array([[0.0, -0.5], [0.0, 0.5], [-1.0, 0.5], [-1.0, -0.5]]) * g.size[:2]
    ax.add_patch(Polygon(_outline_world(plate, outcome.link_pose)[:-1], closed=True,
                         fc="#1f4fff", ec="#1f4fff", label=f"{link.value} link"))  # fmt: skip
    # The commanded path of the bumper's centre (unicycle, the action held for its duration).
    x0, y0, yaw0 = pose_to_se2(robot)
    wz = math.radians(ACTIONS_DEG.get(outcome.action, 0.0))
    t = np.linspace(0.0, PUSH_DURATION, 50)
    yaw = yaw0 + wz * t
    if abs(wz) > 1e-9:
        bx = x0 + PUSH_SPEED / wz * (np.sin(yaw) - np.sin(yaw0))
        by = y0 - PUSH_SPEED / wz * (np.cos(yaw) - np.cos(yaw0))
    else:
        bx, by = x0 + PUSH_SPEED * t * np.cos(yaw0), y0 + PUSH_SPEED * t * np.sin(yaw0)
    reach = BODY_FRONT + 0.05
    px, py = bx + reach * np.cos(yaw), by + reach * np.sin(yaw)
    ax.plot(px, py, color="#5060a0", lw=1.5,
            label=f"commanded path ({PUSH_SPEED * PUSH_DURATION:g} m)")  # fmt: skip
    ax.annotate("", xy=(px[-1], py[-1]), xytext=(px[-3], py[-3]),
                arrowprops={"arrowstyle": "->", "color": "#5060a0", "lw": 1.5})  # fmt: skip
    start = _outline_world(outline, outcome.initial)
    ax.fill(start[:, 0], start[:, 1], fc="#bbbbbb", ec="#444444", lw=1.2,
            label="object before the push")  # fmt: skip
    if outcome.features_xy:
        f = np.asarray(outcome.features_xy)
        ax.plot(f[:, 0], f[:, 1], ".", ms=2.0, color="#333333", label="surface features")
    ll = np.asarray(outcome.log_likelihoods)
    weight = np.exp(ll - ll.max())
    for i in reversed(range(1, len(outcome.predictions))):
        p = _outline_world(outline, outcome.predictions[i])
        ax.plot(p[:, 0], p[:, 1], color="#ff8c00", lw=0.8, alpha=0.25 + 0.6 * weight[i],
                label="other predictions" if i == 1 else None)  # fmt: skip
    best = _outline_world(outline, outcome.predictions[0])
    ax.plot(best[:, 0], best[:, 1], color="#d62728", lw=2.2,
            label=f"best prediction (d_norm {outcome.ours['d_norm']:.3f})")  # fmt: skip
    base = _outline_world(outline, outcome.baseline)
    ax.plot(base[:, 0], base[:, 1], "--", color="#7f3fbf", lw=1.6,
            label=f"baseline (d_norm {outcome.base['d_norm']:.3f})")  # fmt: skip
    truth = _outline_world(outline, outcome.truth)
    ax.plot(truth[:, 0], truth[:, 1], color="#2ca02c", lw=2.6, label="true final pose")
    for pose, colour in ((outcome.initial, "#444444"), (outcome.truth, "#2ca02c"),
                         (outcome.predictions[0], "#d62728")):  # fmt: skip
        ax.plot(pose[0], pose[1], "+", color=colour, ms=9, mew=1.5)
    pts = np.vstack([start, truth, best, base, _outline_world(body, robot)])
    lo, hi = pts.min(axis=0) - 0.08, pts.max(axis=0) + 0.08
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.set_xlabel("x in odom (m)")
    ax.set_ylabel("y in odom (m)")
    ax.set_title(
        f"{outcome.object}: {outcome.action} push with the {link.value} link "
        f"(friction {outcome.friction:.2f})",
        fontsize=10,
    )
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)
    ours, base = outcome.ours, outcome.base
    notes = (
        f"best prediction: d_lin {ours['d_lin']:.3f} m, d_ang {ours['d_ang']:.4f}\n"
        f"baseline:        d_lin {base['d_lin']:.3f} m, d_ang {base['d_ang']:.4f}\n"
        f"{len(outcome.predictions)} predictions, {outcome.compute_time * 1000:.0f} ms"
    )
    ax.text(1.02, 0.02, notes, transform=ax.transAxes, fontsize=7.5, family="monospace",
            va="bottom")  # fmt: skip
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)
    return path


# ------------------------------------------------------------------ the run


class DemoError(RuntimeError):
    """The demo cannot go on; the message says why and what to do."""


#: Camera shots (each with its own noise) tried per push before a refusal skips it.
PUSH_ATTEMPTS = 2


class PushRefusedError(DemoError):
    """``/predict_push`` refused one push (the demo reports it and goes on)."""


def run(args: argparse.Namespace) -> int:
    from pioneer_push_predictor.push_service import shipped_model_path
    from pioneer_push_predictor.sim import load_object
    from pioneer_push_predictor.sim.errors import SimError

    model = args.model if args.model is not None else shipped_model_path()
    if not model.is_file():
        print(
            f"demo: no model at {model}. The shipped model belongs there; train one "
            "(`pioneer-push collect`, `pioneer-push train`) and pass --model FILE",
            file=sys.stderr,
        )
        return 2
    try:
        specs = [load_object(name) for name in args.objects]
    except (SimError, OSError, ValueError) as err:
        print(f"demo: {err} (see `pioneer-push objects`)", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        outcomes = _run_chain(args, model, specs)
    except DemoError as err:
        print(f"demo: {err}", file=sys.stderr)
        print(f"demo: the nodes' logs are in {args.out / 'nodes.log'}", file=sys.stderr)
        return 1
    summary = {
        "model": str(model),
        "seed": args.seed,
        "env_contacts": args.env_contacts,
        "domain_id": os.environ.get("ROS_DOMAIN_ID", "0"),
        "pushes": [asdict(o) for o in outcomes],
        "mean_d_norm": {
            "ours": float(np.mean([o.ours["d_norm"] for o in outcomes])),
            "baseline": float(np.mean([o.base["d_norm"] for o in outcomes])),
        },
    }
    summary_path = args.out / "summary.json"
    summary_path.write_text(json.dumps(summary, indent=2) + "\n")
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print()
        print(format_table(outcomes))
        print()
        for o in outcomes:
            print(f"picture: {o.picture}")
        print(f"summary: {summary_path}")
    return 0


def _say(args: argparse.Namespace, text: str) -> None:
    # Progress goes to stderr with --json, so stdout stays machine-readable.
    print(f"demo: {text}", file=sys.stderr if args.json else sys.stdout, flush=True)


def _run_chain(args: argparse.Namespace, model: Path, specs: list) -> list[PushOutcome]:
    import rclpy

    from pioneer_push_predictor.commands.bringup import start_chain, stop_chain
    from pioneer_push_predictor.config import config_files

    log_path = args.out / "nodes.log"
    domain = os.environ.get("ROS_DOMAIN_ID", "0")
    _say(args, f"starting the node chain on ROS_DOMAIN_ID {domain} (model {model})")
    _say(args, f"node logs: {log_path}")
    rclpy.init(args=["--ros-args"])
    try:
        client = _DemoClient()
        try:
            client.check_no_chain_running()
            with log_path.open("w") as log:
                node_args = {
                    "fake_pioneer_driver": {"camera_rate": "0.0", "odom_rate": "50.0",
                                            "object": str(specs[0].source),
                                            "world": getattr(args, "world", "nominal")},
                    "predictor_node": {"seed": str(args.seed)},
                }  # fmt: skip
                children = start_chain(config_files(), model=model, node_args=node_args,
                                       output=log, announce=False)  # fmt: skip
                try:
                    client.wait_for_chain(children)
                    try:
                        outcomes = _pushes(args, client, specs)
                    except DemoError as err:
                        raise DemoError(f"{err}{_dead_children(children)}") from err
                    if not outcomes:
                        msg = "the predictor refused every push (see the lines above)"
                        raise DemoError(msg)
                    return outcomes
                finally:
                    _say(args, "stopping the node chain")
                    stop_chain(children, grace=5.0)
        finally:
            client.close()
    finally:
        rclpy.utilities.try_shutdown()


def _dead_children(children) -> str:
    """``"; fake_pioneer_driver exited (signal 9)"`` for the nodes that are gone, else ''."""
    time.sleep(0.5)  # a node that just died is reaped
    dead = []
    for c in children:
        code = c.process.poll()
        if code is not None:
            dead.append(f"{c.name} exited ({f'signal {-code}' if code < 0 else f'code {code}'})")
    return f"; {', '.join(dead)}" if dead else ""


def _pushes(args: argparse.Namespace, client, specs: list) -> list[PushOutcome]:
    from pioneer_push_predictor.geometry import make_pose, quat_from_yaw
    from pioneer_push_predictor.sim import viewing_pose

    rng = np.random.default_rng(args.seed)
    outcomes = []
    total = len(specs) * len(args.actions)
    k = 0
    for spec in specs:
        for action in args.actions:
            k += 1
            yaw = float(rng.uniform(-np.pi, np.pi))
            friction = float(rng.uniform(0.15, 0.35))
            seed = int(rng.integers(2**31 - 1))
            object_pose = make_pose([OBJECT_DISTANCE, 0.0, 0.0], quat_from_yaw(yaw))
            view = viewing_pose(object_pose, heading=0.0)
            _say(args, f"[{k}/{total}] {spec.name}, {action} push: placing it at x "
                 f"{OBJECT_DISTANCE:.2f} m, yaw {math.degrees(yaw):+.0f}°, friction "
                 f"{friction:.2f}; taking a camera shot")  # fmt: skip
            outcome = None
            for attempt in range(1, PUSH_ATTEMPTS + 1):
                try:
                    outcome = _one_push(
                        args, client, spec, action, object_pose, view, friction, seed + attempt - 1
                    )
                    break
                except PushRefusedError as err:
                    again = "; a new camera shot" if attempt < PUSH_ATTEMPTS else ""
                    _say(args, f"[{k}/{total}] {err}{again}")
            if outcome is None:
                _say(args, f"[{k}/{total}] skipped")
                continue
            outcome.score()
            picture = args.out / f"push_{k:02d}_{spec.name}_{action}.png"
            draw_push(outcome, spec.outline(), picture)
            outcome.picture = str(picture)
            _say(args, f"[{k}/{total}] d_norm ours {outcome.ours['d_norm']:.3f}, baseline "
                 f"{outcome.base['d_norm']:.3f}; picture {picture}")  # fmt: skip
            outcomes.append(outcome)
    return outcomes


def _one_push(args, client, spec, action, object_pose, view, friction, seed) -> PushOutcome:
    from pioneer_push_predictor.geometry import compose
    from pioneer_push_predictor.learning import BaselinePredictor
    from pioneer_push_predictor.robot import Link

    wz = math.radians(ACTIONS_DEG[action])
    source = str(spec.source)
    features = None
    for attempt in range(SHOT_ATTEMPTS):
        stamp = client.reset(source, object_pose, view, friction, seed)
        try:
            features = client.features_after(stamp, SHOT_WAIT_S)
            break
        except DemoError:
            # A 5 MB best-effort cloud can be lost on the way; the reset takes a new shot.
            _say(args, f"    no features {SHOT_WAIT_S:g} s after the shot (attempt "
                 f"{attempt + 1} of {SHOT_ATTEMPTS}); resetting again")  # fmt: skip
    if features is None:
        msg = (
            f"no surface features of {spec.name} after {SHOT_ATTEMPTS} camera shots: see "
            "pointcloud_node's messages in nodes.log"
        )
        raise DemoError(msg)
    _say(args, f"    {len(features)} surface features; calling /predict_push "
         f"(RO+{args.env_contacts}OE)")  # fmt: skip
    answer = client.predict(
        PUSH_SPEED, wz, PUSH_DURATION, args.env_contacts, stamp, getattr(args, "predictor", "")
    )
    link_pose, robot_pose = answer["link_pose"], answer["robot_pose"]
    link = Link(answer["link"])
    _say(args, f"    {answer['message']}; {answer['compute_time'] * 1000:.0f} ms in the "
         "predictor; executing the push from the returned start pose")  # fmt: skip
    initial, truth = client.execute(PUSH_SPEED, wz, PUSH_DURATION, robot_pose)
    predictions = compose(answer["motions"], initial)
    baseline = BaselinePredictor().predict(
        (PUSH_SPEED, wz, PUSH_DURATION), link=link, link_pose=link_pose, true_object_pose=initial
    )
    return PushOutcome(
        object=spec.name,
        action=action,
        link=link.value,
        friction=friction,
        initial=initial.tolist(),
        truth=truth.tolist(),
        predictions=predictions.tolist(),
        log_likelihoods=[float(v) for v in answer["log_likelihoods"]],
        baseline=baseline.object_poses[0].tolist(),
        link_pose=link_pose.tolist(),
        robot_pose=robot_pose.tolist(),
        features_xy=features[:, :2].tolist(),
        compute_time=float(answer["compute_time"]),
    )


class _DemoClient:
    """The demo's ROS side: one node spun in a background thread."""

    def __init__(self) -> None:
        import threading

        import rclpy
        from geometry_msgs.msg import PoseStamped
        from pioneer_push_predictor_interfaces.action import ExecutePush
        from pioneer_push_predictor_interfaces.srv import PredictPush, ResetWorld
        from rclpy.action import ActionClient
        from rclpy.executors import MultiThreadedExecutor
        from sensor_msgs.msg import PointCloud2

        from pioneer_push_predictor.ros.predictor_node import LATCHED_QOS

        self._lock = threading.Condition()
        self._features: list = []
        self._truth: list = []
        self.node = rclpy.create_node("pioneer_push_demo")
        self.node.create_subscription(PointCloud2, "surface_features",
                                      self._keep(self._features), LATCHED_QOS)  # fmt: skip
        self.node.create_subscription(PoseStamped, "object/ground_truth",
                                      self._keep(self._truth), 10)  # fmt: skip
        self._reset = self.node.create_client(ResetWorld, "fake_pioneer/reset")
        self._execute = ActionClient(self.node, ExecutePush, "execute_push")
        self._predict = self.node.create_client(PredictPush, "predict_push")
        self._executor = MultiThreadedExecutor(num_threads=2)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            self._executor.spin()
        except ExternalShutdownException:
            pass

    def _keep(self, store: list):
        def callback(msg) -> None:
            with self._lock:
                store.append(msg)
                del store[:-5]
                self._lock.notify_all()

        return callback

    def close(self) -> None:
        self._execute.destroy()
        self._executor.shutdown(timeout_sec=5.0)
        self._thread.join(timeout=5.0)
        self.node.destroy_node()

    # ------------------------------------------------------------------ chain

    def check_no_chain_running(self) -> None:
        time.sleep(1.0)  # discovery
        if self._predict.service_is_ready() or self._reset.service_is_ready():
            domain = os.environ.get("ROS_DOMAIN_ID", "0")
            msg = (
                f"a node chain is already running on ROS_DOMAIN_ID {domain} (/predict_push or "
                "/fake_pioneer/reset answers): stop it, or run the demo with another "
                "ROS_DOMAIN_ID"
            )
            raise DemoError(msg)

    def wait_for_chain(self, children) -> None:
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        for client in (self._reset, self._predict):
            while not client.wait_for_service(timeout_sec=0.5):
                dead = [c.name for c in children if c.process.poll() is not None]
                if dead:
                    msg = f"{', '.join(dead)} exited during start-up"
                    raise DemoError(msg)
                if time.monotonic() > deadline:
                    msg = f"{client.srv_name} did not appear within {STARTUP_TIMEOUT_S:g} s"
                    raise DemoError(msg)
        while not self._execute.wait_for_server(timeout_sec=0.5):
            if time.monotonic() > deadline:
                msg = f"the execute_push action did not appear within {STARTUP_TIMEOUT_S:g} s"
                raise DemoError(msg)

    def _call(self, client, request, what: str):
        import threading

        done = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(STEP_TIMEOUT_S):
            msg = f"{what}: no answer within {STEP_TIMEOUT_S:g} s"
            raise DemoError(msg)
        return future.result()

    def _now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def reset(self, source: str, object_pose, robot_pose, friction: float, seed: int) -> float:
        """Reset the world; the time before the call (later messages are of the new world)."""
        from pioneer_push_predictor_interfaces.srv import ResetWorld

        from pioneer_push_predictor.ros import conversions as conv

        request = ResetWorld.Request(object=source, friction=friction, seed=seed)
        request.object_pose = conv.pose_to_msg(object_pose)
        request.robot_pose = conv.pose_to_msg(robot_pose)
        before = self._now()
        response = self._call(self._reset, request, "/fake_pioneer/reset")
        if not response.success:
            msg = f"/fake_pioneer/reset refused: {response.message}"
            raise DemoError(msg)
        return before

    def _wait_for(self, store: list, after: float, what: str, timeout: float = STEP_TIMEOUT_S):
        from pioneer_push_predictor.ros import conversions as conv

        deadline = time.monotonic() + timeout
        with self._lock:
            while True:
                fresh = [m for m in store if conv.time_from_msg(m.header.stamp) >= after]
                if fresh:
                    return fresh[-1]
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    msg = f"no {what} within {timeout:g} s"
                    raise DemoError(msg)
                self._lock.wait(remaining)

    def features_after(self, stamp: float, timeout: float) -> np.ndarray:
        from pioneer_push_predictor.ros.pointcloud2 import cloud_to_features

        msg = self._wait_for(self._features, stamp, "surface features", timeout)
        return cloud_to_features(msg)[0]

    def truth_after(self, stamp: float) -> np.ndarray:
        from pioneer_push_predictor.ros import conversions as conv

        return conv.pose_from_msg(self._wait_for(self._truth, stamp, "ground truth").pose)

    def predict(
        self, vx: float, wz: float, duration: float, env: int, stamp: float, predictor: str = ""
    ) -> dict:
        """The answer for the object seen after ``stamp`` (retries until the predictor has
        it); ``predictor``: a name the node serves, "" for its default."""
        from pioneer_push_predictor_interfaces.srv import PredictPush

        from pioneer_push_predictor.ros import conversions as conv

        request = PredictPush.Request(duration=duration, num_env_contacts=env)
        request.predictor = predictor
        request.action.linear.x, request.action.angular.z = vx, wz
        deadline = time.monotonic() + STEP_TIMEOUT_S
        # An answer (or a refusal) may be about the previous object — the close-up shot from
        # the last push's start pose — while the new shot is on its way: the header of
        # object_pose says which shot it is about. Ask again until it is about the new one.
        while True:
            response = self._call(self._predict, request, "/predict_push")
            fresh = conv.time_from_msg(response.object_pose.header.stamp) >= stamp
            if fresh and response.status == PredictPush.Response.OK:
                break
            if fresh and response.status != PredictPush.Response.NO_OBJECT:
                msg = f"/predict_push refused (status {response.status}): {response.message}"
                raise PushRefusedError(msg)
            if time.monotonic() > deadline:
                msg = "the predictor never saw the new object"
                raise DemoError(msg)
            time.sleep(0.1)
        return {
            "message": response.message,
            "link": response.link,
            "motions": np.array([conv.pose_from_msg(p) for p in response.predicted_motions.poses]),
            "object_pose": conv.pose_from_msg(response.object_pose.pose),
            "link_pose": conv.pose_from_msg(response.link_pose.pose),
            "robot_pose": conv.pose_from_msg(response.robot_pose.pose),
            "predictions": np.array(
                [conv.pose_from_msg(p) for p in response.predicted_object_poses.poses]
            ),
            "log_likelihoods": np.array(response.log_likelihoods),
            "compute_time": response.compute_time,
        }

    def execute(
        self, vx: float, wz: float, duration: float, start_pose: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """Run ``execute_push`` from ``start_pose``; the object's true start and final poses."""
        import threading

        from pioneer_push_predictor_interfaces.action import ExecutePush

        from pioneer_push_predictor.ros import conversions as conv

        goal = ExecutePush.Goal(duration=duration, use_start_pose=True)
        goal.twist.linear.x, goal.twist.angular.z = vx, wz
        goal.start_pose = conv.pose_to_msg(start_pose)
        accepted, finished = threading.Event(), threading.Event()
        holder: dict = {}

        def on_result(future) -> None:
            holder["result"] = future.result().result
            finished.set()

        def on_goal(future) -> None:
            handle = future.result()
            holder["accepted"] = handle.accepted
            accepted.set()
            if handle.accepted:
                handle.get_result_async().add_done_callback(on_result)

        self._execute.send_goal_async(goal).add_done_callback(on_goal)
        if not accepted.wait(STEP_TIMEOUT_S) or not holder["accepted"]:
            raise DemoError("push_executor did not accept the push")
        if not finished.wait(duration + STEP_TIMEOUT_S):
            raise DemoError(f"execute_push gave no result within {duration + STEP_TIMEOUT_S:g} s")
        result = holder["result"]
        if result.status == ExecutePush.Result.START_FAILED:
            raise PushRefusedError(f"the robot cannot start there: {result.message}")
        if not result.success:
            raise DemoError(f"execute_push failed (status {result.status}): {result.message}")
        if not result.object_pose_known:
            raise DemoError("execute_push saw no /object/ground_truth")
        start = conv.pose_from_msg(result.object_start_pose.pose)
        return start, conv.pose_from_msg(result.object_pose.pose)
