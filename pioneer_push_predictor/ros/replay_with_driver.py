"""Replay a recorded push with the fake driver standing in for the robot, and compare.

:func:`replay_with_driver` takes one push of a bag (:mod:`pioneer_push_predictor.bags.pushes`)
and

1. starts ``fake_pioneer_driver`` as a process of its own, as ``pioneer-push bringup``
   does (camera only on reset, running at ``rate`` × real time, publishing ``/clock``), and
   resets it over ``/fake_pioneer/reset`` to the bag's state at the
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

A driver that dies on the way (killed, crashed) ends the replay within a quarter second
(:data:`~pioneer_push_predictor.ros.client.CHECK_S`):
one zero twist is sent on ``cmd_vel`` (the robot stops, should anything still drive it),
no further command, and the :class:`BagError` names the dead node ("fake_pioneer_driver
exited (signal 9)") and how far the push had come.
"""

from __future__ import annotations

import math
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from geometry_msgs.msg import Twist, TwistStamped
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, qos_profile_sensor_data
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
from pioneer_push_predictor.ros.client import (
    ChainClient,
    ChainNames,
    Service,
    Stream,
    predict_request,
)
from pioneer_push_predictor.ros.errors import NoAnswerError, RefusedError, RosError
from pioneer_push_predictor.ros.player import BagPublisher
from pioneer_push_predictor.ros.pointcloud2 import xyz_to_cloud
from pioneer_push_predictor.ros.processes import (
    Child,
    exit_description,
    node_command,
    node_environment,
    stop_chain,
)
from pioneer_push_predictor.sim import DEFAULT_FRICTION_RANGE, SimError, load_object

#: Longest wait for the driver's service, its first messages and the predictor's answer.
TIMEOUT_S = 30.0
#: Reset requests sent before giving up (each waits TIMEOUT_S / RESET_ATTEMPTS).
RESET_ATTEMPTS = 3
#: Where the point-cloud node of ``pioneer-push bringup`` listens for the camera.
CHAIN_CLOUD_TOPIC = "/camera/depth/points"
DRIVER_MODULE = "pioneer_push_predictor.ros.fake_pioneer_driver"
#: Seconds each stop signal may take when the driver is stopped at the end.
DRIVER_STOP_GRACE_S = 5.0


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
            msg = f"the replay rate must be > 0, got {self.rate}"
            raise BagError(msg)
        if self.friction is not None and not self.friction > 0:
            msg = f"the friction must be > 0, got {self.friction}"
            raise BagError(msg)
        if self.settle_s < 0 or self.predictor_timeout_s < 0:
            msg = "the settle time and the predictor timeout must be >= 0 s"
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
    reader: BagReader,
    options: DriverReplayOptions = DriverReplayOptions(),
    context: Context | None = None,
) -> Comparison:
    """Re-simulate one recorded push with a fake driver and compare (module docstring).

    ``context``: an initialised rclpy context (default: the default context); the driver
    and the client's node live in it until the end.

    Raises:
        BagError: no such push, no robot pose, unknown object, a refused reset, or a
            driver that does not answer.
    """
    topics = options.topics
    pushes = extract_pushes(reader, topics)
    if not 0 <= options.push < len(pushes):
        msg = f"bag {reader.path} has {len(pushes)} push(es); push {options.push} is not one"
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
        return _run(context, reader, options, push, object_ref, object_name, friction,
                    object_start, link)  # fmt: skip


def replay_bag_with_driver(
    bag: str | Path,
    options: DriverReplayOptions = DriverReplayOptions(),
    warn: Callable[[str], None] | None = None,
    say: Callable[[], None] | None = None,
) -> Comparison:
    """:func:`replay_with_driver` on the bag at ``bag`` (``warn`` gets the reader's
    warnings; ``say()`` is called once the bag is open), in a context of its own with the
    large-message DDS profile.

    Raises:
        BagError: as :func:`replay_with_driver`, and for a bag that cannot be read.
    """
    import rclpy

    from pioneer_push_predictor.ros.dds import use_large_message_profile

    context = Context()
    try:
        with BagReader(bag, warn=warn) as reader:
            if say is not None:
                say()
            use_large_message_profile()
            rclpy.init(context=context)
            return replay_with_driver(reader, options, context)
    finally:
        rclpy.try_shutdown(context=context)


def _object_file(reader: BagReader, options: DriverReplayOptions, tmp: Path) -> tuple[str, str]:
    if options.object:
        return options.object, options.object
    text = object_description(reader, options.topics)
    if text is None:
        msg = (
            f"bag {reader.path} has no {options.topics.description}: name the object with "
            "its library name or file (see pioneer-push objects)"
        )
        raise BagError(msg)
    path = tmp / "recorded_object.yaml"
    path.write_text(text, encoding="utf-8")
    first = text.splitlines()[0].lstrip("# ").strip() if text.strip() else ""
    return str(path), f"the bag's object ({first[:40]})" if first else "the bag's object"


def _link(push: RecordedPush, seed: int) -> robot.Link:
    if push.shot_before is None:
        return robot.Link.FRONT
    assert push.robot_start is not None  # replay_with_driver checked it
    try:
        link, _distance = nearest_link(push.shot_before, push.robot_start, rng=seed)
    except BagError:
        return robot.Link.FRONT
    return link


def _parameter_text(value: bool | float | int | str) -> str:
    """A ``-p name:=value`` value as the ROS command line reads it back (YAML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def _start_driver(options: DriverReplayOptions, object_ref: str, stamped: bool) -> Child:
    """``fake_pioneer_driver`` as a child process (own session; output to our stderr)."""
    topics = options.topics
    params: dict[str, bool | float | int | str] = {
        "camera_rate": 0.0,
        "odom_rate": 20.0,
        "real_time_factor": float(options.rate),
        "publish_clock": True,
        "object": str(object_ref),
        "seed": int(options.seed),
        "cmd_vel_topic": topics.cmd_vel,
        "cmd_vel_stamped": stamped,
        "odom_topic": topics.odom,
        "ground_truth_topic": topics.ground_truth,
    }
    extra = []
    for name, value in params.items():
        extra += ["-p", f"{name}:={_parameter_text(value)}"]
    process = subprocess.Popen(
        node_command(DRIVER_MODULE, [], extra),
        start_new_session=True,
        env=node_environment(),
        stdin=subprocess.DEVNULL,
        stdout=sys.stderr,
    )
    return Child("fake_pioneer_driver", process)


def _alive(driver: Child) -> Callable[[], None]:
    """A check that raises :class:`RosError` once the driver's process has ended."""

    def check() -> None:
        if driver.process.poll() is not None:
            raise RosError(f"{driver.name} {exit_description(driver.process.returncode)}")

    return check


def _run(context, reader, options, push, object_ref, object_name, friction, object_start,
         link):  # fmt: skip
    topics = options.topics
    stamped = reader.info.topic(topics.cmd_vel).msgtype == TWIST_STAMPED
    names = ChainNames(odom=topics.odom, ground_truth=topics.ground_truth, cmd_vel=topics.cmd_vel)
    driver = _start_driver(options, object_ref, stamped)
    client = None
    try:
        client = ChainClient(context, name="bag_player", names=names, timeout=TIMEOUT_S,
                             streams=(Stream.ODOM, Stream.GROUND_TRUTH, Stream.CLOCK),
                             check=_alive(driver))  # fmt: skip
        # The shot goes to the point-cloud node's input, whatever the bag called its camera.
        camera = client.node.create_publisher(
            PointCloud2, CHAIN_CLOUD_TOPIC, qos_profile_sensor_data
        )
        log = client.node.get_logger()
        object_placed = _reset(client, push, object_ref, object_start, friction, options)
        shot = push.shot_before
        if shot is not None:  # stamped in the driver's time, as its odometry
            stamp = conv.time_to_msg(max(client.sim_time(), 0.0))
            camera.publish(xyz_to_cloud(shot.points, shot.frame_id, stamp, dense=False))
        log.info("world reset; asking the predictor")
        predicted, status = _predict(client, push, link, options)
        log.info("replaying the push's cmd_vel")
        end = _replay_commands(client, reader, push, options)
        client.wait_sim_time(end + options.settle_s)
        seen = client.count(Stream.GROUND_TRUTH)
        truth = client.wait_count(Stream.GROUND_TRUTH, seen, what="the driver's ground truth")
        resimulated = conv.pose_from_msg(truth.pose)
        odom = client.latest(Stream.ODOM)
        robot_end = conv.pose_from_msg(odom.pose.pose) if odom is not None else None
    except RosError as err:
        dead = driver.process.poll() is not None and driver.name not in str(err)
        why = f"; {driver.name} {exit_description(driver.process.returncode)}" if dead else ""
        raise BagError(f"{err}{why}") from err
    finally:
        if client is not None:
            client.close()
        stop_chain([driver], grace=DRIVER_STOP_GRACE_S)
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


def _reset(
    client: ChainClient,
    push: RecordedPush,
    object_ref: str,
    object_start: np.ndarray,
    friction: float,
    options: DriverReplayOptions,
) -> np.ndarray:
    """Reset the driver to the bag's start state; the object's pose it then reports."""
    assert push.robot_start is not None  # replay_with_driver checked it
    client.wait_for_servers([Service.RESET], TIMEOUT_S, check=client.check)
    seen = client.count(Stream.GROUND_TRUTH)
    # A service found by discovery may not be matched both ways yet: a request or its
    # answer can then be lost, so ask again rather than wait for the whole timeout.
    why = "no answer"
    for attempt in range(1, RESET_ATTEMPTS + 1):
        client.node.get_logger().info(
            f"resetting the fake driver to the bag's start state (try {attempt})"
        )
        try:
            client.reset(str(object_ref), object_start, push.robot_start, friction=friction,
                         seed=options.seed, timeout=TIMEOUT_S / RESET_ATTEMPTS)  # fmt: skip
            break
        except NoAnswerError:
            continue
        except RefusedError as err:
            why = err.message
            raise BagError(f"the fake driver refused the bag's start state: {why}") from err
    else:
        raise BagError(f"the fake driver refused the bag's start state: {why}")
    truth = client.wait_count(Stream.GROUND_TRUTH, seen, what="the driver's ground truth")
    return conv.pose_from_msg(truth.pose)


def _predict(
    client: ChainClient, push: RecordedPush, link: robot.Link, options: DriverReplayOptions
) -> tuple[np.ndarray | None, str]:
    """``(best predicted final pose or None, status text)``."""
    if options.predictor_timeout_s <= 0:
        return None, "not asked (predictor timeout 0)"
    if not client.wait_for_server(Service.PREDICT, options.predictor_timeout_s):
        return None, (
            f"no /predict_push service within {options.predictor_timeout_s:g} s "
            "(start one with `pioneer-push bringup` without its driver)"
        )
    assert push.robot_start is not None  # replay_with_driver checked it
    request = predict_request(
        push.twist,
        push.duration,
        link="side" if link is not robot.Link.FRONT else "front",
        num_env_contacts=options.num_env_contacts,
        num_predictions=1,
        link_pose=robot.link_pose_from_base(push.robot_start, link),
    )
    try:
        answer = client.predict(request, timeout=TIMEOUT_S)
    except NoAnswerError:
        return None, f"/predict_push did not answer within {TIMEOUT_S:g} s"
    except RefusedError as err:
        return None, err.message or "refused without a reason"
    if not len(answer.predicted_object_poses):
        return None, "answered with no prediction"
    return answer.predicted_object_poses[0], "ok"


def _replay_commands(client: ChainClient, reader, push, options) -> float:
    """Publish the push's cmd_vel messages and the one ending it, bytes as recorded, each
    when the driver's clock reaches its time; returns the simulated time of the push's end."""
    topic = options.topics.cmd_vel
    info = reader.info.topic(topic)
    publisher = BagPublisher(client.node, [info])
    # Made now, so that it is matched with the driver's subscription when a stop is needed.
    stop = _StopPublisher(client, topic, info.msgtype == TWIST_STAMPED)
    try:
        if not publisher.wait_for_subscribers(TIMEOUT_S):
            raise BagError(f"the fake driver did not subscribe to {topic}")
        window = (
            m for m in reader.messages([topic]) if push.start_ns <= m.timestamp_ns <= push.end_ns
        )
        client.wait_sim_time(0.0)
        t0 = client.sim_time()
        try:
            for message in window:
                client.wait_sim_time(t0 + (message.timestamp_ns - push.start_ns) / 1e9)
                publisher.publish_recorded(message)
        except RosError as err:
            done = max(client.sim_time() - t0, 0.0)
            stop.send()
            msg = (
                f"push {push.index} stopped after {done:.2f} of {push.duration:.2f} s: a zero "
                f"twist sent on {topic}, no further command: {err}"
            )
            raise RosError(msg) from err
        publisher.flush()
        return t0 + push.duration
    finally:
        stop.destroy()
        publisher.destroy()


class _StopPublisher:
    """One zero twist on ``topic`` on demand (Twist, or TwistStamped as the bag's): a replay
    that stops mid-push stops the robot rather than leave its last command to the driver's
    timeout."""

    #: Longest wait (s) for the zero twist to be acknowledged by its subscribers.
    ACK_TIMEOUT_S = 1.0

    def __init__(self, client: ChainClient, topic: str, stamped: bool) -> None:
        self._node = client.node
        self._kind = TwistStamped if stamped else Twist
        self._publisher = self._node.create_publisher(self._kind, topic, QoSProfile(depth=10))

    def send(self) -> None:
        msg = self._kind()
        if isinstance(msg, TwistStamped):
            msg.header.stamp = self._node.get_clock().now().to_msg()
            msg.header.frame_id = "base_link"
        self._publisher.publish(msg)
        self._publisher.wait_for_all_acked(Duration(seconds=self.ACK_TIMEOUT_S))

    def destroy(self) -> None:
        self._node.destroy_publisher(self._publisher)
