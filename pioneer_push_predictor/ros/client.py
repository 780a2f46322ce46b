"""The one client of the node chain (docs/interfaces.md): reset the fake driver's world, ask
``/predict_push``, execute a push through ``push_executor``'s ``execute_push`` action or hold
a twist on ``cmd_vel`` directly, and wait for what the world says (``/object/ground_truth``,
``/odom``, ``/surface_features``, the camera, ``/clock``) — each with a timeout, and an
error (:mod:`pioneer_push_predictor.ros.errors`) that says what did not answer.

:class:`ChainClient` owns one node, spun in the background by a
:class:`~pioneer_push_predictor.ros.spin.Spinner`; its methods block the calling thread
(call them from a program's thread, never from a callback). It subscribes only to the
streams it is given (:class:`Stream`): a 640×480 camera cloud is 5 MB, and a program that
does not read it should not receive it.

For a node spinning elsewhere: :func:`wait_future`, :func:`call` (a service with a timeout)
and :func:`wait_until`; for one call from a node that is not spinning (a command line):
:func:`call_once` (:func:`predict_once`: with rclpy's set-up and shut-down).
:func:`predict_request` builds a ``PredictPush`` request; :func:`response_to_dict` and
:func:`format_answer` give its answer as data and as text.

Poses are ``(7,)`` arrays ``[x, y, z, qx, qy, qz, qw]`` in odom; times are seconds of the
node's clock; twists are ``(vx m/s, wz rad/s)`` in base_link.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from enum import Enum
from types import TracebackType
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from pioneer_push_predictor_interfaces.action import ExecutePush
from pioneer_push_predictor_interfaces.srv import PredictPush, ResetWorld
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import PointCloud2

from pioneer_push_predictor.ros import conversions as conv
from pioneer_push_predictor.ros.errors import NoAnswerError, RefusedError
from pioneer_push_predictor.ros.spin import Spinner

#: Default longest wait for an answer or a message (s).
DEFAULT_TIMEOUT_S = 30.0
#: Messages kept per stream (the newest).
KEEP = 5
#: Poll period of :func:`wait_until` (s).
POLL_S = 0.01
#: How often a waiting :class:`ChainClient` calls its ``check`` (s).
CHECK_S = 0.25
#: Pause between two ``/predict_push`` requests waiting for a new shot (s).
PREDICT_RETRY_S = 0.1
#: Rate of :meth:`ChainClient.hold` (Hz; a Pioneer driver wants at least 10 Hz).
HOLD_RATE_HZ = 10.0
#: Wait for discovery before :meth:`ChainClient.chain_running` looks (s).
DISCOVERY_S = 1.0


# ------------------------------------------------------------------ functions


def wait_future(future: Any, timeout: float, what: str = "the request") -> Any:
    """The result of an rclpy future that a spinning executor completes; raises
    :class:`NoAnswerError` ("``what``: no answer within … s") after ``timeout`` s."""
    done = threading.Event()
    future.add_done_callback(lambda _f: done.set())
    if not done.wait(timeout):
        msg = f"{what}: no answer within {timeout:g} s"
        raise NoAnswerError(msg)
    return future.result()


def call(client: Any, request: Any, timeout: float, what: str | None = None) -> Any:
    """The response of service ``client`` (of a node spinning elsewhere) to ``request``.

    A request without an answer in ``timeout`` s is dropped (a late answer is ignored) and
    raises :class:`NoAnswerError`.
    """
    future = client.call_async(request)
    try:
        return wait_future(future, timeout, what or client.srv_name)
    except NoAnswerError:
        client.remove_pending_request(future)
        raise


def wait_until(predicate: Callable[[], Any], timeout: float, what: str) -> None:
    """Return once ``predicate()`` is true; :class:`NoAnswerError` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            msg = f"timed out after {timeout:g} s waiting for {what}"
            raise NoAnswerError(msg)
        time.sleep(POLL_S)


def call_once(
    srv_type: Any, name: str, request: Any, timeout: float, context: Context | None = None
) -> Any:
    """One call of service ``name`` from a short-lived node (not spun elsewhere): waits up
    to ``timeout`` s for the service, then up to ``timeout`` s for the answer; raises
    :class:`NoAnswerError` if either does not come."""
    node = rclpy.create_node("pioneer_push_client", context=context)
    try:
        client = node.create_client(srv_type, name)
        if not client.wait_for_service(timeout_sec=timeout):
            msg = f"no {name} service within {timeout:g} s"
            raise NoAnswerError(msg)
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
        if not future.done():
            msg = f"{name}: no answer within {timeout:g} s"
            raise NoAnswerError(msg)
        return future.result()
    finally:
        node.destroy_node()


def predict_once(request: Any, service: str, timeout: float) -> Any:
    """One ``PredictPush`` call from a process that runs no other ROS: initialises rclpy,
    :func:`call_once`, shuts it down again; raises :class:`NoAnswerError` without an
    answer."""
    rclpy.init(args=["--ros-args"])
    try:
        return call_once(PredictPush, service, request, timeout)
    finally:
        rclpy.utilities.try_shutdown()


def predict_request(
    twist: Sequence[float] | np.ndarray,
    duration: float,
    *,
    link: str = "",
    num_env_contacts: int = 0,
    num_predictions: int = 0,
    predictor: str = "",
    link_pose: np.ndarray | None = None,
    object_pose: np.ndarray | None = None,
) -> PredictPush.Request:
    """A ``PredictPush`` request: twist ``(vx, wz)`` held ``duration`` s; ``link`` "" for the
    best of both; 0 predictions for the node's default; ``link_pose`` / ``object_pose``
    (odom) set the ``use_…`` flags."""
    request = PredictPush.Request(
        link=link,
        duration=float(duration),
        num_env_contacts=int(num_env_contacts),
        num_predictions=int(num_predictions),
        predictor=predictor,
    )
    request.action.linear.x, request.action.angular.z = float(twist[0]), float(twist[1])
    if link_pose is not None:
        request.use_link_pose = True
        request.link_pose = conv.pose_to_msg(link_pose)
    if object_pose is not None:
        request.use_object_pose = True
        request.object_pose = conv.pose_to_msg(object_pose)
    return request


# ------------------------------------------------------------------ records


class Stream(Enum):
    """What a :class:`ChainClient` may listen to."""

    FEATURES = "features"  # /surface_features (PointCloud2, latched as predictor_node's)
    GROUND_TRUTH = "ground_truth"  # /object/ground_truth (PoseStamped)
    ODOM = "odom"  # /odom (Odometry)
    CLOUD = "cloud"  # /camera/depth/points (PointCloud2, sensor-data QoS)
    CLOCK = "clock"  # /clock of a driver running in simulated time


class Service(Enum):
    """The servers a :class:`ChainClient` talks to."""

    RESET = "reset"  # the fake driver's ResetWorld service
    PREDICT = "predict"  # predictor_node's PredictPush service
    EXECUTE = "execute"  # push_executor's ExecutePush action


@dataclass(frozen=True)
class ChainNames:
    """Topic, service and action names (the package's defaults; a robot's may differ)."""

    reset: str = "/fake_pioneer/reset"
    predict: str = "/predict_push"
    execute: str = "/execute_push"
    features: str = "/surface_features"
    ground_truth: str = "/object/ground_truth"
    odom: str = "/odom"
    cloud: str = "/camera/depth/points"
    clock: str = "/clock"
    cmd_vel: str = "/cmd_vel"

    def of(self, item: Stream | Service) -> str:
        """The name of a stream or a server."""
        return str(getattr(self, item.value))


@dataclass(frozen=True)
class PredictAnswer:
    """A ``/predict_push`` answer, converted: poses ``(7,)``, ``(N, 7)`` arrays in odom
    (``predicted_motions`` the object's rigid motions ``W``, predicted = ``W`` ∘ start),
    ``log_likelihoods`` ``(N,)``, ``covariances`` ``(36 N,)`` as sent, ``object_stamp`` the
    time of the shot the answer is about."""

    status: int
    message: str
    link: str
    predictor: str
    object_pose: np.ndarray
    object_stamp: float
    link_pose: np.ndarray
    robot_pose: np.ndarray
    predicted_object_poses: np.ndarray
    predicted_motions: np.ndarray
    log_likelihoods: np.ndarray
    covariances: np.ndarray
    compute_time: float

    @property
    def success(self) -> bool:
        return self.status == PredictPush.Response.OK

    @classmethod
    def from_msg(cls, r: PredictPush.Response) -> PredictAnswer:
        def poses(array: Any) -> np.ndarray:
            return np.array([conv.pose_from_msg(p) for p in array.poses]).reshape(-1, 7)

        return cls(
            status=int(r.status),
            message=r.message,
            link=r.link,
            predictor=r.predictor,
            object_pose=conv.pose_from_msg(r.object_pose.pose),
            object_stamp=conv.time_from_msg(r.object_pose.header.stamp),
            link_pose=conv.pose_from_msg(r.link_pose.pose),
            robot_pose=conv.pose_from_msg(r.robot_pose.pose),
            predicted_object_poses=poses(r.predicted_object_poses),
            predicted_motions=poses(r.predicted_motions),
            log_likelihoods=np.array(r.log_likelihoods, dtype=np.float64),
            covariances=np.array(r.covariances, dtype=np.float64),
            compute_time=float(r.compute_time),
        )


@dataclass(frozen=True)
class ResetResult:
    """A done reset: the stamp of the new world's first messages (``stamp``: every message
    stamped at or after it is of the new world; from a driver that does not say, the
    client's clock just before the request) and the driver's message (what it placed,
    with which friction)."""

    stamp: float
    message: str


@dataclass(frozen=True)
class PushResult:
    """An executed push: the robot's poses at its start and end, the object's (None when
    no object pose was published), seconds the twist was held."""

    robot_start: np.ndarray
    robot_end: np.ndarray
    object_start: np.ndarray | None
    object_end: np.ndarray | None
    elapsed: float
    message: str


class _Store:
    """The newest messages of one stream and how many arrived."""

    def __init__(self) -> None:
        self.messages: list[Any] = []
        self.count = 0


_STREAM_TYPES: dict[Stream, Any] = {
    Stream.FEATURES: PointCloud2,
    Stream.GROUND_TRUTH: PoseStamped,
    Stream.ODOM: Odometry,
    Stream.CLOUD: PointCloud2,
    Stream.CLOCK: ClockMsg,
}


def _stream_qos(stream: Stream) -> QoSProfile:
    if stream is Stream.FEATURES:
        from pioneer_push_predictor.ros.predictor_node import LATCHED_QOS

        return LATCHED_QOS
    if stream is Stream.CLOUD:
        return qos_profile_sensor_data
    return QoSProfile(depth=10)


# ------------------------------------------------------------------ the client


class ChainClient:
    """A node that talks to the node chain, spun in the background until :meth:`close`.

    ``streams``: what to subscribe to (:class:`Stream`); ``cmd_vel``: publish twists
    (:meth:`hold`); ``timeout``: the default longest wait of every method (s);
    ``threads``: the executor's threads (1: single-threaded, see ``Spinner``);
    ``check``: called every :data:`CHECK_S` while waiting for a stream or the clock, may
    raise (a node's process died) to end the wait at once.
    Service clients are made on first use.
    """

    def __init__(
        self,
        context: Context | None = None,
        *,
        name: str = "pioneer_push_client",
        streams: Iterable[Stream] = (),
        cmd_vel: bool = False,
        names: ChainNames = ChainNames(),
        timeout: float = DEFAULT_TIMEOUT_S,
        threads: int = 1,
        check: Callable[[], None] | None = None,
    ) -> None:
        self.names = names
        self.timeout = timeout
        self.check = check
        self.node = rclpy.create_node(name, context=context)
        self._changed = threading.Condition()
        self._stores = {stream: _Store() for stream in streams}
        for stream, store in self._stores.items():
            self.node.create_subscription(
                _STREAM_TYPES[stream], names.of(stream), self._keeper(store), _stream_qos(stream)
            )
        self._cmd = (
            self.node.create_publisher(Twist, names.cmd_vel, QoSProfile(depth=10))
            if cmd_vel
            else None
        )
        self._servers: dict[Service, Any] = {}
        self._servers_lock = threading.Lock()
        self._spinner = Spinner(self.node.context, [self.node], threads=threads)

    def _keeper(self, store: _Store) -> Callable[[Any], None]:
        def keep(msg: Any) -> None:
            with self._changed:
                store.messages.append(msg)
                del store.messages[:-KEEP]
                store.count += 1
                self._changed.notify_all()

        return keep

    def close(self) -> None:
        """Stop spinning and destroy the node (and the action client)."""
        self._spinner.stop()
        action = self._servers.get(Service.EXECUTE)
        if action is not None:
            action.destroy()
        self.node.destroy_node()

    def __enter__(self) -> ChainClient:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def now(self) -> float:
        """The node's clock (s)."""
        return float(self.node.get_clock().now().nanoseconds * 1e-9)

    def _wait(self, timeout: float | None) -> float:
        return self.timeout if timeout is None else timeout

    # ------------------------------------------------------------------ streams

    def _store(self, stream: Stream) -> _Store:
        store = self._stores.get(stream)
        if store is None:
            msg = f"this client does not listen to {self.names.of(stream)} ({stream.name})"
            raise ValueError(msg)
        return store

    def count(self, stream: Stream) -> int:
        """How many messages of ``stream`` arrived so far."""
        with self._changed:
            return self._store(stream).count

    def latest(self, stream: Stream) -> Any | None:
        """The newest message of ``stream``, None before the first."""
        with self._changed:
            messages = self._store(stream).messages
            return messages[-1] if messages else None

    def _wait_for(self, stream: Stream, pick: Callable[[_Store], Any], timeout: float,
                  what: str) -> Any:  # fmt: skip
        store = self._store(stream)
        deadline = time.monotonic() + timeout
        with self._changed:
            while True:
                found = pick(store)
                if found is not None:
                    return found
                if self.check is not None:
                    self.check()
                remaining = deadline - time.monotonic()
                if remaining <= 0.0:
                    msg = f"timed out after {timeout:g} s waiting for {what}"
                    raise NoAnswerError(msg)
                self._changed.wait(min(remaining, CHECK_S))

    def wait_count(
        self, stream: Stream, seen: int, timeout: float | None = None, what: str = ""
    ) -> Any:
        """The newest message of ``stream`` once more than ``seen`` have arrived (``seen``
        from :meth:`count` before whatever should cause the message)."""
        return self._wait_for(
            stream,
            lambda s: s.messages[-1] if s.count > seen else None,
            self._wait(timeout),
            what or f"a new message on {self.names.of(stream)}",
        )

    def wait_stamped(
        self, stream: Stream, after: float, timeout: float | None = None, what: str = ""
    ) -> Any:
        """The newest message of ``stream`` whose header stamp is at or after ``after``."""

        def fresh(store: _Store) -> Any:
            new = [m for m in store.messages if conv.time_from_msg(m.header.stamp) >= after]
            return new[-1] if new else None

        return self._wait_for(
            stream, fresh, self._wait(timeout), what or f"a message on {self.names.of(stream)}"
        )

    def features_after(self, after: float, timeout: float | None = None) -> np.ndarray:
        """Feature poses ``(N, 7)`` of the newest ``/surface_features`` stamped ≥ ``after``."""
        from pioneer_push_predictor.ros.pointcloud2 import cloud_to_features

        msg = self.wait_stamped(Stream.FEATURES, after, timeout, "surface features")
        return cloud_to_features(msg)[0]

    def truth_after(self, after: float, timeout: float | None = None) -> np.ndarray:
        """The object's true pose, from the newest ground truth stamped ≥ ``after``."""
        msg = self.wait_stamped(Stream.GROUND_TRUTH, after, timeout, "ground truth")
        return conv.pose_from_msg(msg.pose)

    def sim_time(self) -> float:
        """The driver's simulated time from ``/clock`` (−inf before the first)."""
        msg = self.latest(Stream.CLOCK)
        return -np.inf if msg is None else conv.time_from_msg(msg.clock)

    def wait_sim_time(self, t: float, timeout: float | None = None) -> None:
        """Block until the driver's ``/clock`` reaches ``t`` (s)."""
        timeout = self._wait(timeout)
        store = self._store(Stream.CLOCK)

        def reached(s: _Store) -> bool | None:
            return True if s.messages and conv.time_from_msg(s.messages[-1].clock) >= t else None

        try:
            self._wait_for(Stream.CLOCK, reached, timeout, "clock")
        except NoAnswerError:
            last = conv.time_from_msg(store.messages[-1].clock) if store.messages else -np.inf
            msg = f"the driver's clock stopped at {last:.3f} s (waiting for {t:.3f})"
            raise NoAnswerError(msg) from None

    # ------------------------------------------------------------------ servers

    def _server(self, which: Service) -> Any:
        with self._servers_lock:
            server = self._servers.get(which)
            if server is None:
                name = self.names.of(which)
                if which is Service.RESET:
                    server = self.node.create_client(ResetWorld, name)
                elif which is Service.PREDICT:
                    server = self.node.create_client(PredictPush, name)
                else:
                    server = ActionClient(self.node, ExecutePush, name)
                self._servers[which] = server
            return server

    def ready(self, which: Service) -> bool:
        """Whether the server answers (discovered) now."""
        server = self._server(which)
        if which is Service.EXECUTE:
            return bool(server.server_is_ready())
        return bool(server.service_is_ready())

    def wait_for_server(self, which: Service, timeout: float | None = None) -> bool:
        """Whether the server appeared within ``timeout`` s."""
        server = self._server(which)
        timeout = self._wait(timeout)
        if which is Service.EXECUTE:
            return bool(server.wait_for_server(timeout_sec=timeout))
        return bool(server.wait_for_service(timeout_sec=timeout))

    def wait_for_servers(
        self,
        which: Iterable[Service],
        timeout: float | None = None,
        check: Callable[[], None] | None = None,
    ) -> None:
        """Wait until every server in ``which`` answers, at most ``timeout`` s in all;
        ``check()`` is called twice a second meanwhile and may raise (a server's process
        died). Raises :class:`NoAnswerError` naming the server that did not appear."""
        timeout = self._wait(timeout)
        deadline = time.monotonic() + timeout
        for server in which:
            while not self.wait_for_server(server, 0.5):
                if check is not None:
                    check()
                if time.monotonic() > deadline:
                    kind = "action" if server is Service.EXECUTE else "service"
                    msg = f"the {self.names.of(server)} {kind} did not appear within {timeout:g} s"
                    raise NoAnswerError(msg)

    def chain_running(self) -> bool:
        """Whether a fake driver or a predictor already answers here (after discovery)."""
        self._server(Service.RESET)
        self._server(Service.PREDICT)
        time.sleep(DISCOVERY_S)
        return self.ready(Service.PREDICT) or self.ready(Service.RESET)

    def reset(
        self,
        object_name: str,
        object_pose: np.ndarray,
        robot_pose: np.ndarray,
        *,
        friction: float = 0.0,
        seed: int = 0,
        keep_object: bool = False,
        timeout: float | None = None,
    ) -> ResetResult:
        """Reset the fake driver's world (``object_name``: library name or file; friction
        ≤ 0 samples one). The result's ``stamp`` is the driver's stamp of the new world's
        first messages: odometry, ground truth, camera shots and features stamped at or
        after it are of the new world. Raises :class:`NoAnswerError`, or
        :class:`RefusedError` with the driver's reason."""
        timeout = self._wait(timeout)
        name = self.names.reset
        request = ResetWorld.Request(
            object=object_name, friction=float(friction), seed=int(seed), keep_object=keep_object
        )
        request.object_pose = conv.pose_to_msg(object_pose)
        request.robot_pose = conv.pose_to_msg(robot_pose)
        client = self._server(Service.RESET)
        if not client.wait_for_service(timeout_sec=timeout):
            msg = f"no {name} service within {timeout:g} s"
            raise NoAnswerError(msg)
        before = self.now()
        response = call(client, request, timeout, name)
        if not response.success:
            msg = f"{name} refused: {response.message}"
            raise RefusedError(msg, message=response.message)
        stamp = conv.time_from_msg(response.stamp)
        return ResetResult(stamp if stamp > 0.0 else before, response.message)

    def predict(
        self, request: PredictPush.Request, *, after: float | None = None,
        timeout: float | None = None,
    ) -> PredictAnswer:  # fmt: skip
        """The answer to ``request``; raises :class:`RefusedError` (with the answer's
        ``status``) for a refusal, :class:`NoAnswerError` if none comes.

        ``after``: the answer must be about a shot taken at or after this time. An answer
        about an older shot (the predictor has not seen the new one yet), or ``NO_OBJECT``,
        is asked again until ``timeout``; a refusal about the new shot raises.
        """
        timeout = self._wait(timeout)
        name = self.names.predict
        client = self._server(Service.PREDICT)
        deadline = time.monotonic() + timeout
        while True:
            answer = PredictAnswer.from_msg(call(client, request, timeout, name))
            fresh = after is None or answer.object_stamp >= after
            if fresh and answer.success:
                return answer
            if fresh and (after is None or answer.status != PredictPush.Response.NO_OBJECT):
                msg = f"{name} refused (status {answer.status}): {answer.message}"
                raise RefusedError(msg, status=answer.status, message=answer.message)
            if time.monotonic() > deadline:
                raise NoAnswerError("the predictor never saw the new object")
            time.sleep(PREDICT_RETRY_S)

    def execute(
        self,
        twist: Sequence[float],
        duration: float,
        *,
        start_pose: np.ndarray | None = None,
        settle_time: float = 0.0,
        timeout: float | None = None,
    ) -> PushResult:
        """Execute one push through ``execute_push``: from ``start_pose`` (odom) if given,
        ``twist`` ``(vx, wz)`` for ``duration`` s. Raises :class:`RefusedError` with the
        result's status (``START_FAILED``: the robot cannot start there) and
        :class:`NoAnswerError` (no answer within ``timeout``, or ``duration`` + ``timeout``
        for the result)."""
        timeout = self._wait(timeout)
        name = self.names.execute
        goal = ExecutePush.Goal(duration=float(duration), settle_time=float(settle_time))
        goal.twist.linear.x, goal.twist.angular.z = float(twist[0]), float(twist[1])
        if start_pose is not None:
            goal.use_start_pose = True
            goal.start_pose = conv.pose_to_msg(start_pose)
        action = self._server(Service.EXECUTE)
        handle = wait_future(action.send_goal_async(goal), timeout, f"{name} (the goal)")
        if not handle.accepted:
            raise RefusedError("push_executor did not accept the push")
        result = wait_future(
            handle.get_result_async(), duration + timeout, f"{name} (the result)"
        ).result
        if result.status == ExecutePush.Result.START_FAILED:
            msg = f"the robot cannot start there: {result.message}"
            raise RefusedError(msg, status=result.status, message=result.message)
        if not result.success:
            msg = f"{name} failed (status {result.status}): {result.message}"
            raise RefusedError(msg, status=result.status, message=result.message)
        known = result.object_pose_known
        return PushResult(
            robot_start=conv.pose_from_msg(result.robot_start_pose.pose),
            robot_end=conv.pose_from_msg(result.robot_pose.pose),
            object_start=conv.pose_from_msg(result.object_start_pose.pose) if known else None,
            object_end=conv.pose_from_msg(result.object_pose.pose) if known else None,
            elapsed=float(result.elapsed),
            message=result.message,
        )

    def hold(
        self, twist: Sequence[float], duration: float, rate: float = HOLD_RATE_HZ
    ) -> tuple[float, float]:
        """Publish ``twist`` ``(vx, wz)`` on ``cmd_vel`` at ``rate`` Hz for ``duration`` s
        (wall clock), then a zero twist; the node's clock (s) right after the first twist
        and right after the zero one went out: the window the robot was commanded, which
        on a busy machine can start later than the call."""
        if self._cmd is None:
            raise ValueError("this client was made without cmd_vel=True")
        msg = Twist()
        msg.linear.x, msg.angular.z = float(twist[0]), float(twist[1])
        period = 1.0 / rate
        start = time.monotonic()
        first = math.nan
        for k in range(round(duration * rate)):
            time.sleep(max(0.0, start + k * period - time.monotonic()))
            self._cmd.publish(msg)
            if k == 0:
                first = self.now()
        time.sleep(max(0.0, start + duration - time.monotonic()))
        self._cmd.publish(Twist())
        last = self.now()
        return (last if math.isnan(first) else first), last


# ------------------------------------------------------------------ answers as text


def _pose_list(p: Any) -> list[float]:
    return [p.position.x, p.position.y, p.position.z,
            p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]  # fmt: skip


def response_to_dict(response: PredictPush.Response) -> dict[str, Any]:
    """A ``PredictPush`` answer as plain data (``pioneer-push predict --json``): poses as
    ``[x, y, z, qx, qy, qz, qw]`` in odom."""
    return {
        "success": bool(response.success),
        "message": response.message,
        "object_pose": _pose_list(response.object_pose.pose),
        "link_pose": _pose_list(response.link_pose.pose),
        "robot_pose": _pose_list(response.robot_pose.pose),
        "predicted_object_poses": [_pose_list(p) for p in response.predicted_object_poses.poses],
        "log_likelihoods": list(response.log_likelihoods),
        "compute_time": response.compute_time,
    }


def _fmt(pose: list[float]) -> str:
    yaw = math.degrees(
        math.atan2(
            2.0 * (pose[6] * pose[5] + pose[3] * pose[4]),
            1.0 - 2.0 * (pose[4] ** 2 + pose[5] ** 2),
        )
    )
    return f"x {pose[0]:+.3f}  y {pose[1]:+.3f}  z {pose[2]:+.3f}  yaw {yaw:+7.2f}°"


def format_answer(answer: dict[str, Any]) -> str:
    """The readable form of :func:`response_to_dict`'s answer: the poses with their yaw,
    the predictions best first with their log-likelihoods, or the refusal."""
    if not answer["success"]:
        return f"refused: {answer['message']}"
    lines = [
        f"object now   {_fmt(answer['object_pose'])}",
        f"link pose    {_fmt(answer['link_pose'])}",
        f"robot start  {_fmt(answer['robot_pose'])}",
        f"{len(answer['predicted_object_poses'])} predictions, best first "
        f"({answer['compute_time'] * 1000:.0f} ms):",
    ]
    for i, (pose, ll) in enumerate(
        zip(answer["predicted_object_poses"], answer["log_likelihoods"], strict=True)
    ):
        lines.append(f"  {i + 1:2d}. {_fmt(pose)}  log-lik {ll:9.2f}")
    if answer["message"]:
        lines.append(answer["message"])
    return "\n".join(lines)
