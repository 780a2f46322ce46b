"""Replay a recorded push with the fake driver standing in for the robot, and compare.

:func:`replay_with_driver` takes one push of a bag (:mod:`pioneer_push_predictor.bags.pushes`)
and

1. starts a :class:`FakePioneerDriver` in this process (camera only on reset, running at
   ``rate`` × real time) and resets it over ``/fake_pioneer/reset`` to the bag's state at the
   push's start: robot from ``/odom``, object from ``/object/ground_truth`` — or, without
   ground truth, estimated from the shot before the push; the object's shape from the bag's
   ``/object/description`` or the caller's object name/file;
2. publishes the recorded shot before the push on the camera topic, stamped now (the
   driver's odometry is "now", so the point-cloud node can place it), and asks
   ``/predict_push`` for the recorded push (its twist, duration and link pose), if a
   predictor answers;
3. replays the push's ``cmd_vel`` messages, bytes as recorded, with their original timing
   in the driver's *simulated* time (it publishes ``/clock``; a command is sent when the
   simulation reaches its due time), lets the driver answer with odometry, waits
   ``settle_s`` more simulated seconds, and reads the driver's ``/object/ground_truth``.
   Pacing by the simulation's clock makes the result independent of ``rate`` (the driver's
   real-time factor) and of CPU load: paced by the wall clock, a driver falling 16 %
   behind real time drove the cuboid bag's robot 66 mm short.

The :class:`Comparison` holds the recorded, re-simulated and predicted final object poses
and the robot's recorded vs. re-simulated final pose; :func:`format_comparison` prints it.
"""

from __future__ import annotations

import math
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from pioneer_push_predictor_interfaces.srv import PredictPush, ResetWorld
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import PointCloud2

from pioneer_push_predictor import robot
from pioneer_push_predictor.bags import BagError, BagReader
from pioneer_push_predictor.bags.pushes import (
    TWIST_STAMPED,
    PushTopics,
    RecordedPush,
    extract_pushes,
    nearest_link,
    object_description,
    object_pose_from_shot,
    odometry_hint,
)
from pioneer_push_predictor.geometry import make_pose, pose_distance, quat_from_yaw, yaw_from_quat
from pioneer_push_predictor.ros import conversions as conv
from pioneer_push_predictor.ros.player import BagPublisher
from pioneer_push_predictor.ros.pointcloud2 import xyz_to_cloud
from pioneer_push_predictor.sim import DEFAULT_FRICTION_RANGE, SimError, load_object

#: Longest wait for the driver's service, its first messages and the predictor's answer.
TIMEOUT_S = 30.0
#: Reset requests sent before giving up (each waits TIMEOUT_S / RESET_ATTEMPTS).
RESET_ATTEMPTS = 3
#: Where the point-cloud node of ``pioneer-push bringup`` listens for the camera.
CHAIN_CLOUD_TOPIC = "/camera/depth/points"
#: Seconds per spin step of the executors: how quickly a stop is noticed.
SPIN_STEP_S = 0.05
#: Longest wait for a spin thread to finish its callback when stopping.
STOP_TIMEOUT_S = 5.0


@dataclass(frozen=True)
class DriverReplayOptions:
    """How to replay: which push; time scale; the object and friction (None: from the bag,
    else the middle of the default range); link (None: nearest to the object in the shot);
    seconds the world may settle after the last command (simulated); how long to wait for
    a predictor (0: do not ask); object–environment experts for the prediction."""

    push: int = 0
    rate: float = 1.0
    object: str | None = None
    friction: float | None = None
    link: str | None = None
    seed: int = 0
    settle_s: float = 1.0
    predictor_timeout_s: float = 2.0
    num_env_contacts: int = 3
    topics: PushTopics = field(default_factory=PushTopics)

    def __post_init__(self) -> None:
        if not self.rate > 0:
            msg = f"--rate must be > 0, got {self.rate}"
            raise BagError(msg)
        if self.friction is not None and not self.friction > 0:
            msg = f"--friction must be > 0, got {self.friction}"
            raise BagError(msg)
        if self.settle_s < 0 or self.predictor_timeout_s < 0:
            msg = "--settle and --predictor-timeout must be >= 0 s"
            raise BagError(msg)


@dataclass(frozen=True)
class Comparison:
    """Final object poses ``(7,)`` (odom) of one push: recorded (``recorded_source`` says
    from what), re-simulated by the driver, predicted (None with ``predictor`` saying why);
    the robot's recorded and re-simulated final poses; the push itself."""

    bag: str
    push: int
    twist: tuple[float, float]
    duration: float
    link: str
    object: str
    friction: float
    object_start: np.ndarray
    recorded: np.ndarray | None
    recorded_source: str
    resimulated: np.ndarray | None
    predicted: np.ndarray | None
    predictor: str
    robot_recorded: np.ndarray | None
    robot_resimulated: np.ndarray | None

    def errors(self) -> dict[str, dict[str, float]]:
        """``{"resimulated"|"predicted"|"robot": {"d_lin": m, "d_ang": 1 − (q·q')²}}`` against
        the recorded pose, where both exist."""
        pairs = {
            "resimulated": (self.resimulated, self.recorded),
            "predicted": (self.predicted, self.recorded),
            "robot": (self.robot_resimulated, self.robot_recorded),
        }
        out = {}
        for name, (a, b) in pairs.items():
            if a is not None and b is not None:
                d_lin, d_ang = pose_distance(a, b)
                out[name] = {"d_lin": float(d_lin), "d_ang": float(d_ang)}
        return out

    def to_dict(self) -> dict:
        def pose(p):
            return None if p is None else [float(v) for v in p]

        return {
            "bag": self.bag,
            "push": self.push,
            "twist": list(self.twist),
            "duration": self.duration,
            "link": self.link,
            "object": self.object,
            "friction": self.friction,
            "object_start": pose(self.object_start),
            "recorded": pose(self.recorded),
            "recorded_source": self.recorded_source,
            "resimulated": pose(self.resimulated),
            "predicted": pose(self.predicted),
            "predictor": self.predictor,
            "robot_recorded": pose(self.robot_recorded),
            "robot_resimulated": pose(self.robot_resimulated),
            "errors": self.errors(),
        }


def _fmt(pose: np.ndarray | None) -> str:
    if pose is None:
        return "—"
    yaw = math.degrees(float(yaw_from_quat(pose[3:])))
    return f"x {pose[0]:+.3f}  y {pose[1]:+.3f}  yaw {yaw:+7.2f}°"


def format_comparison(c: Comparison) -> str:
    """A readable table: one row per pose, errors against the recorded pose."""
    errors = c.errors()

    def err(name: str) -> str:
        e = errors.get(name)
        return "" if e is None else f"   d_lin {e['d_lin'] * 1000:6.1f} mm  d_ang {e['d_ang']:.4f}"

    lines = [
        f"push {c.push} of {c.bag}: vx {c.twist[0]:+.3f} m/s, "
        f"wz {math.degrees(c.twist[1]):+.1f}°/s for {c.duration:.2f} s, {c.link} link, "
        f"{c.object}, friction {c.friction:.3f}",
        f"  object start          {_fmt(c.object_start)}",
        f"  object final recorded {_fmt(c.recorded)}   ({c.recorded_source})",
        f"  re-simulated          {_fmt(c.resimulated)}{err('resimulated')}",
        f"  predicted             {_fmt(c.predicted)}{err('predicted')}",
        f"  robot final recorded  {_fmt(c.robot_recorded)}",
        f"  robot re-simulated    {_fmt(c.robot_resimulated)}{err('robot')}",
    ]
    if c.predicted is None:
        lines.append(f"  predictor unavailable: {c.predictor}")
    return "\n".join(lines)


class _Listener:
    """Latest driver output (odometry, ground truth, simulated time)."""

    def __init__(self, node: Node, topics: PushTopics) -> None:
        self.odom: Odometry | None = None
        self.truth: PoseStamped | None = None
        self.truth_count = 0
        self.sim_time = -math.inf
        self._ticked = threading.Condition()
        node.create_subscription(Odometry, topics.odom, self._on_odom, QoSProfile(depth=10))
        node.create_subscription(
            PoseStamped, topics.ground_truth, self._on_truth, QoSProfile(depth=10)
        )
        node.create_subscription(ClockMsg, "/clock", self._on_clock, QoSProfile(depth=10))

    def _on_clock(self, msg: ClockMsg) -> None:
        with self._ticked:
            self.sim_time = conv.time_from_msg(msg.clock)
            self._ticked.notify_all()

    def wait_sim_time(self, t: float, timeout: float = TIMEOUT_S) -> None:
        """Block until the driver's clock reaches ``t`` (s)."""
        with self._ticked:
            if not self._ticked.wait_for(lambda: self.sim_time >= t, timeout):
                msg = f"the driver's clock stopped at {self.sim_time:.3f} s (waiting for {t:.3f})"
                raise BagError(msg)

    def _on_odom(self, msg: Odometry) -> None:
        self.odom = msg

    def _on_truth(self, msg: PoseStamped) -> None:
        self.truth = msg
        self.truth_count += 1


def _wait(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            msg = f"timed out after {timeout:g} s waiting for {what}"
            raise BagError(msg)
        time.sleep(0.01)


def _call(node: Node, client, request, timeout: float):
    done = threading.Event()
    future = client.call_async(request)
    future.add_done_callback(lambda _f: done.set())
    if not done.wait(timeout):
        client.remove_pending_request(future)
        return None
    return future.result()


def _start_object(push: RecordedPush, seed: int) -> tuple[np.ndarray, str]:
    if push.object_before is not None:
        return push.object_before, "ground truth"
    if push.shot_before is None:
        msg = f"push {push.index} has neither ground truth nor a camera shot before it"
        raise BagError(msg)
    pose = object_pose_from_shot(push.shot_before, rng=seed)
    yaw = float(yaw_from_quat(pose[3:]))
    return make_pose([pose[0], pose[1], 0.0], quat_from_yaw(yaw)), "camera shot"


def _recorded_end(push: RecordedPush, seed: int) -> tuple[np.ndarray | None, str]:
    if push.object_after is not None:
        return push.object_after, "ground truth"
    if push.shot_after is None:
        return None, "no ground truth and no shot after the push"
    try:
        return object_pose_from_shot(push.shot_after, rng=seed), "the shot after the push"
    except BagError as err:
        return None, str(err)


def replay_with_driver(
    node: Node, reader: BagReader, options: DriverReplayOptions = DriverReplayOptions()
) -> Comparison:
    """Re-simulate one recorded push with a fake driver and compare (module docstring).

    ``node`` must not be spinning; it is spun here, with the driver, until the end.

    Raises:
        BagError: no such push, no robot pose, unknown object, a refused reset, or a
            driver that does not answer.
    """
    topics = options.topics
    pushes = extract_pushes(reader, topics)
    if not 0 <= options.push < len(pushes):
        msg = f"bag {reader.path} has {len(pushes)} push(es); --push {options.push} is not one"
        raise BagError(msg)
    push = pushes[options.push]
    if push.robot_start is None:
        why = odometry_hint(reader, topics) or f"no {topics.odom} before push {push.index}"
        msg = f"bag {reader.path}: {why}: no start pose for the robot"
        raise BagError(msg)
    with tempfile.TemporaryDirectory() as tmp:
        object_ref, object_name = _object_file(reader, options, Path(tmp))
        try:
            spec = load_object(object_ref)
        except SimError as err:
            raise BagError(f"cannot use object {object_name}: {err}") from err
        friction = options.friction or spec.friction or float(np.mean(DEFAULT_FRICTION_RANGE))
        object_start, _source = _start_object(push, options.seed)
        link = robot.parse_link(options.link) if options.link else _link(push, options.seed)
        return _run(node, reader, options, push, object_ref, object_name, friction,
                    object_start, link)  # fmt: skip


def _object_file(reader: BagReader, options: DriverReplayOptions, tmp: Path) -> tuple[str, str]:
    if options.object:
        return options.object, options.object
    text = object_description(reader, options.topics)
    if text is None:
        msg = (
            f"bag {reader.path} has no {options.topics.description}: name the object with "
            "--object NAME|FILE (see pioneer-push objects)"
        )
        raise BagError(msg)
    path = tmp / "recorded_object.yaml"
    path.write_text(text, encoding="utf-8")
    first = text.splitlines()[0].lstrip("# ").strip() if text.strip() else ""
    return str(path), f"the bag's object ({first[:40]})" if first else "the bag's object"


def _link(push: RecordedPush, seed: int) -> robot.Link:
    if push.shot_before is None:
        return robot.Link.FRONT
    try:
        link, _distance = nearest_link(push.shot_before, push.robot_start, rng=seed)
    except BagError:
        return robot.Link.FRONT
    return link


class NodeSpinner:
    """Spins each node on its own single-threaded executor, in its own thread, until
    :meth:`stop`. A single-threaded executor runs every callback in its spin thread, so once
    the threads are joined no callback is in flight: the executors can be shut down and the
    nodes destroyed without a callback meeting a destroyed entity (with a multi-threaded
    executor one could, and rclpy then prints "The following exception was never
    retrieved: cannot use Destroyable because destruction was requested")."""

    def __init__(self, context, nodes: list[Node]) -> None:
        self._context = context
        self._stop = threading.Event()
        self._executors = []
        self._threads = []
        for node in nodes:
            executor = SingleThreadedExecutor(context=context)
            executor.add_node(node)
            thread = threading.Thread(
                target=self._spin, args=(executor,), daemon=True, name=f"spin {node.get_name()}"
            )
            self._executors.append(executor)
            self._threads.append(thread)
        for thread in self._threads:
            thread.start()

    def _spin(self, executor: SingleThreadedExecutor) -> None:
        try:
            while not self._stop.is_set() and self._context.ok():
                executor.spin_once(timeout_sec=SPIN_STEP_S)
        except ExternalShutdownException:
            pass

    def stop(self) -> None:
        """Stop spinning; returns when every callback has returned (≤ STOP_TIMEOUT_S each)."""
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=STOP_TIMEOUT_S)
        for executor in self._executors:
            executor.shutdown(timeout_sec=0.0)


def _run(node, reader, options, push, object_ref, object_name, friction, object_start, link):
    from pioneer_push_predictor.ros.fake_pioneer_driver import FakePioneerDriver

    topics = options.topics
    stamped = reader.info.topic(topics.cmd_vel).msgtype == TWIST_STAMPED
    overrides = [
        Parameter("camera_rate", value=0.0),
        Parameter("odom_rate", value=20.0),
        Parameter("real_time_factor", value=float(options.rate)),
        Parameter("publish_clock", value=True),
        Parameter("object", value=str(object_ref)),
        Parameter("seed", value=int(options.seed)),
        Parameter("cmd_vel_topic", value=topics.cmd_vel),
        Parameter("cmd_vel_stamped", value=stamped),
        Parameter("odom_topic", value=topics.odom),
        Parameter("ground_truth_topic", value=topics.ground_truth),
    ]
    driver = FakePioneerDriver(context=node.context, parameter_overrides=overrides)
    listener = _Listener(node, topics)
    reset = node.create_client(ResetWorld, "/fake_pioneer/reset")
    # The shot goes to the point-cloud node's input, whatever the bag called its camera topic.
    camera = node.create_publisher(PointCloud2, CHAIN_CLOUD_TOPIC, qos_profile_sensor_data)
    spinner = NodeSpinner(node.context, [driver, node])
    try:
        log = node.get_logger()
        if not reset.wait_for_service(timeout_sec=TIMEOUT_S):
            raise BagError("the fake driver's /fake_pioneer/reset did not appear")
        request = ResetWorld.Request(object=str(object_ref), friction=friction, seed=options.seed)
        request.robot_pose = conv.pose_to_msg(push.robot_start)
        request.object_pose = conv.pose_to_msg(object_start)
        seen = listener.truth_count
        # A service found by discovery may not be matched both ways yet: a request or its
        # answer can then be lost, so ask again rather than wait for the whole timeout.
        reply = None
        for attempt in range(1, RESET_ATTEMPTS + 1):
            log.info(f"resetting the fake driver to the bag's start state (try {attempt})")
            reply = _call(node, reset, request, TIMEOUT_S / RESET_ATTEMPTS)
            if reply is not None:
                break
        if reply is None or not reply.success:
            why = "no answer" if reply is None else reply.message
            raise BagError(f"the fake driver refused the bag's start state: {why}")
        _wait(lambda: listener.truth_count > seen, TIMEOUT_S, "the driver's ground truth")
        object_placed = conv.pose_from_msg(listener.truth.pose)
        shot = push.shot_before
        if shot is not None:  # stamped in the driver's time, as its odometry
            stamp = conv.time_to_msg(max(listener.sim_time, 0.0))
            camera.publish(xyz_to_cloud(shot.points, shot.frame_id, stamp, dense=False))
        log.info("world reset; asking the predictor")
        predicted, status = _predict(node, push, link, options)
        log.info("replaying the push's cmd_vel")
        end = _replay_commands(node, reader, push, options, listener)
        listener.wait_sim_time(end + options.settle_s)
        seen = listener.truth_count
        _wait(lambda: listener.truth_count > seen, TIMEOUT_S, "the driver's ground truth")
        resimulated = conv.pose_from_msg(listener.truth.pose)
        robot_end = conv.pose_from_msg(listener.odom.pose.pose) if listener.odom else None
    finally:
        spinner.stop()
        driver.destroy_node()
    recorded, source = _recorded_end(push, options.seed)
    return Comparison(
        bag=str(reader.path),
        push=push.index,
        twist=(float(push.twist[0]), float(push.twist[1])),
        duration=push.duration,
        link=link.value,
        object=object_name,
        friction=float(friction),
        object_start=object_placed,
        recorded=recorded,
        recorded_source=source,
        resimulated=resimulated,
        predicted=predicted,
        predictor=status,
        robot_recorded=push.robot_end,
        robot_resimulated=robot_end,
    )


def _predict(node: Node, push: RecordedPush, link: robot.Link, options: DriverReplayOptions):
    """``(best predicted final pose or None, status text)``."""
    if options.predictor_timeout_s <= 0:
        return None, "not asked (--predictor-timeout 0)"
    client = node.create_client(PredictPush, "/predict_push")
    try:
        if not client.wait_for_service(timeout_sec=options.predictor_timeout_s):
            return None, (
                f"no /predict_push service within {options.predictor_timeout_s:g} s "
                "(start one with `pioneer-push bringup --no-driver`)"
            )
        request = PredictPush.Request(
            link="side" if link is not robot.Link.FRONT else "front",
            duration=float(push.duration),
            num_env_contacts=int(options.num_env_contacts),
            num_predictions=1,
            use_link_pose=True,
        )
        request.action.linear.x = float(push.twist[0])
        request.action.angular.z = float(push.twist[1])
        request.link_pose = conv.pose_to_msg(robot.link_pose_from_base(push.robot_start, link))
        reply = _call(node, client, request, TIMEOUT_S)
        if reply is None:
            return None, f"/predict_push did not answer within {TIMEOUT_S:g} s"
        if not reply.success:
            return None, reply.message or "refused without a reason"
        if not reply.predicted_object_poses.poses:
            return None, "answered with no prediction"
        return conv.pose_from_msg(reply.predicted_object_poses.poses[0]), "ok"
    finally:
        node.destroy_client(client)


def _replay_commands(node, reader, push, options, listener: _Listener) -> float:
    """Publish the push's cmd_vel messages and the one ending it, bytes as recorded, each
    when the driver's clock reaches its time; returns the simulated time of the push's end."""
    topic = options.topics.cmd_vel
    info = reader.info.topic(topic)
    publisher = BagPublisher(node, [info])
    try:
        if not publisher.wait_for_subscribers(TIMEOUT_S):
            raise BagError(f"the fake driver did not subscribe to {topic}")
        window = (
            m for m in reader.messages([topic]) if push.start_ns <= m.timestamp_ns <= push.end_ns
        )
        listener.wait_sim_time(0.0)
        t0 = listener.sim_time
        for message in window:
            listener.wait_sim_time(t0 + (message.timestamp_ns - push.start_ns) / 1e9)
            publisher.publish_recorded(message)
        publisher.flush()
        return t0 + push.duration
    finally:
        publisher.destroy()
