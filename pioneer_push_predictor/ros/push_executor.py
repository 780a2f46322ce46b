"""``push_executor``: the ``execute_push`` action (ExecutePush) — hold a twist, then stop.

A goal gives the twist, the duration and optionally the start pose. The node

1. checks the goal (finite, within ``max_linear_speed``/``max_angular_speed``/``max_duration``);
2. with a start pose: if a reset service is configured and answers (the fake driver's
   ``fake_pioneer/reset``), places the robot there with ``keep_object`` (the object stays
   as it is); otherwise checks that the robot (``odom``) is within ``start_tolerance`` m and
   ``start_yaw_tolerance`` rad of it;
3. sends the twist on ``cmd_vel`` at ``command_rate`` Hz (20 Hz) for the duration, with
   feedback (elapsed seconds and the latest odometry) at every command;
4. stops the robot (zero twist) at the end, on cancel, and when ``odom`` is silent for more
   than ``odom_timeout`` s (the watchdog: a robot whose odometry stopped is not driven
   blind; when this node's own loop was held up for half that or more — a busy machine —
   it first gives odometry :data:`LATE_LOOP_GRACE_S` to arrive, since it was not looking),
   waits ``settle_time`` s, and answers the robot's start and final poses and,
   where ``object_pose_topic`` carries poses (``/object/ground_truth`` of the fake driver,
   or a tracker's PoseStamped), the object's.

Time is the steady wall clock. Only one goal runs at a time; a second one is refused while
the first drives.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from pioneer_push_predictor_interfaces.action import ExecutePush
from pioneer_push_predictor_interfaces.srv import ResetWorld
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from rclpy.qos import QoSProfile

from pioneer_push_predictor.geometry import pose_to_se2, wrap_angle
from pioneer_push_predictor.ros import conversions as conv
from pioneer_push_predictor.ros.spin import spin_node

R = ExecutePush.Result
#: Zero twists sent at the end (cmd_vel is reliable; a few more cost nothing).
STOP_REPEATS = 3
#: Longest wait for the reset service's answer and for fresh messages after it (s).
RESET_TIMEOUT_S = 10.0
#: When the command loop finds odometry silent after it was itself held up (by half the
#: odom_timeout or more), it waits this long (s) for an odometry message before it stops
#: the robot: the messages of that time may still be queued in the middleware. A soak at
#: load average 16 stopped a push after "0.52 s" of silence in the same millisecond as the
#: driver, held up too, caught up.
LATE_LOOP_GRACE_S = 0.2


def _d(text: str, lo: float | None = None, hi: float | None = None) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=text)
    if lo is not None:
        desc.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
    return desc


#: (name, default, descriptor) of every parameter.
_PARAMETERS: tuple[tuple[str, Any, ParameterDescriptor], ...] = (
    ("cmd_vel_topic", "cmd_vel", _d("Twist commands (base_link)")),
    ("odom_topic", "odom", _d("nav_msgs/Odometry of the robot")),
    ("object_pose_topic", "object/ground_truth",
     _d("PoseStamped of the object (odom); '' = none")),
    ("reset_service", "fake_pioneer/reset",
     _d("ResetWorld service that places the robot at a start pose; '' = none (real robot)")),
    ("command_rate", 20.0, _d("cmd_vel rate while a push runs (Hz)", 1.0, 200.0)),
    ("odom_timeout", 0.5, _d("stop when odom is silent this long (s)", 0.05, 10.0)),
    ("start_tolerance", 0.02, _d("without a reset service: start position tolerance (m)",
                                 0.001, 1.0)),
    ("start_yaw_tolerance", 0.05, _d("without a reset service: start yaw tolerance (rad)",
                                     0.001, 3.2)),
    ("max_linear_speed", 1.2, _d("largest |linear.x| of a goal (m/s)", 0.01, 5.0)),
    ("max_angular_speed", 1.0, _d("largest |angular.z| of a goal (rad/s)", 0.01, 10.0)),
    ("max_duration", 60.0, _d("longest push (s)", 0.1, 3600.0)),
)  # fmt: skip


class GoalFailedError(Exception):
    """Ends a goal with ``status`` and the message."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


@dataclass
class _Latest:
    """The newest message of a topic and when it arrived (steady seconds)."""

    msg: Any = None
    received: float = -math.inf
    count: int = 0


class PushExecutor(Node):
    """Serves ``execute_push`` (see the module docstring)."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("push_executor", **kwargs)
        for name, default, desc in _PARAMETERS:
            self.declare_parameter(name, default, desc)
        g = self.get_parameter
        self._rate = float(g("command_rate").value)
        self._odom_timeout = float(g("odom_timeout").value)
        self._lock = threading.Condition()
        self._odom = _Latest()
        self._object = _Latest()
        self._busy = False

        topics = MutuallyExclusiveCallbackGroup()
        self._work = ReentrantCallbackGroup()
        reliable = QoSProfile(depth=10)
        self._cmd = self.create_publisher(Twist, g("cmd_vel_topic").value, reliable)
        self.create_subscription(Odometry, g("odom_topic").value, self._keep(self._odom),
                                 reliable, callback_group=topics)  # fmt: skip
        object_topic = g("object_pose_topic").value
        #: Does a topic carry the object's pose (the fake driver's ground truth)?
        self._object_topic = bool(object_topic)
        if object_topic:
            self.create_subscription(PoseStamped, object_topic, self._keep(self._object),
                                     reliable, callback_group=topics)  # fmt: skip
        reset = g("reset_service").value
        self._reset = (
            self.create_client(ResetWorld, reset, callback_group=self._work) if reset else None
        )
        self._server = ActionServer(
            self, ExecutePush, "execute_push", self._execute,
            goal_callback=self._on_goal, cancel_callback=lambda _g: CancelResponse.ACCEPT,
            callback_group=self._work,
        )  # fmt: skip

    def destroy_node(self) -> None:
        self._server.destroy()
        super().destroy_node()

    # ------------------------------------------------------------------ topics

    def _keep(self, store: _Latest):
        def callback(msg) -> None:
            with self._lock:
                store.msg, store.received = msg, time.monotonic()
                store.count += 1
                self._lock.notify_all()

        return callback

    def _wait_fresh(self, store: _Latest, after: float, timeout: float, stamp: float = 0.0) -> Any:
        """The first message of ``store`` received after ``after`` (steady s) and stamped
        at or after ``stamp`` (s; 0: any stamp), or None."""

        def fresh() -> bool:
            if store.received <= after:
                return False
            return stamp <= 0.0 or conv.time_from_msg(store.msg.header.stamp) >= stamp

        with self._lock:
            self._lock.wait_for(fresh, timeout)
            return store.msg if fresh() else None

    # ------------------------------------------------------------------ goals

    def _on_goal(self, _goal) -> GoalResponse:
        with self._lock:
            if self._busy:
                self.get_logger().warning("execute_push: refused a goal while a push runs")
                return GoalResponse.REJECT
            self._busy = True
        return GoalResponse.ACCEPT

    def _execute(self, handle) -> ExecutePush.Result:
        result = R()
        try:
            self._run(handle, handle.request, result)
            result.status, result.success = R.OK, True
            result.message = f"pushed for {result.elapsed:.2f} s"
            handle.succeed()
        except GoalFailedError as err:
            self._stop()
            result.status, result.success, result.message = err.status, False, str(err)
            if err.status == R.CANCELED:
                handle.canceled()
            else:
                handle.abort()
        except Exception as err:  # the node must survive any goal
            self._stop()
            self.get_logger().error(f"execute_push failed: {type(err).__name__}: {err}")
            result.status, result.success = R.FAILED, False
            result.message = f"internal error ({type(err).__name__}: {err})"
            handle.abort()
        finally:
            with self._lock:
                self._busy = False
        if not result.success:
            self.get_logger().warning(f"execute_push: {result.message}")
        return result

    def _check(self, goal) -> None:
        t = goal.twist
        vx, wz, duration = t.linear.x, t.angular.z, goal.duration
        values = [t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z,
                  duration, goal.settle_time]  # fmt: skip
        if not all(math.isfinite(v) for v in values):
            raise GoalFailedError(R.BAD_GOAL, "the goal holds a non-finite number")
        g = self.get_parameter
        if abs(vx) > g("max_linear_speed").value:
            msg = f"|twist.linear.x| {abs(vx):g} m/s exceeds {g('max_linear_speed').value:g}"
            raise GoalFailedError(R.BAD_GOAL, msg)
        if abs(wz) > g("max_angular_speed").value:
            msg = f"|twist.angular.z| {abs(wz):g} rad/s exceeds {g('max_angular_speed').value:g}"
            raise GoalFailedError(R.BAD_GOAL, msg)
        if not 0.0 < duration <= g("max_duration").value:
            msg = f"duration {duration:g} s must be in (0, {g('max_duration').value:g}]"
            raise GoalFailedError(R.BAD_GOAL, msg)
        if goal.settle_time < 0.0:
            raise GoalFailedError(R.BAD_GOAL, f"settle_time {goal.settle_time:g} s must be >= 0")
        if goal.use_start_pose:
            q = goal.start_pose.orientation
            if math.sqrt(q.x**2 + q.y**2 + q.z**2 + q.w**2) < 0.5:
                msg = "start_pose.orientation is not a unit quaternion"
                raise GoalFailedError(R.BAD_GOAL, msg)

    def _run(self, handle, goal, result) -> None:
        self._check(goal)
        if goal.use_start_pose:
            self._go_to_start(conv.pose_from_msg(goal.start_pose))
        now = time.monotonic()
        odom = self._wait_fresh(self._odom, now - self._odom_timeout, self._odom_timeout)
        if odom is None:
            msg = f"no odometry on {self.get_parameter('odom_topic').value} for the last " \
                  f"{self._odom_timeout:g} s: not driving blind"  # fmt: skip
            raise GoalFailedError(R.ODOM_SILENT, msg)
        self._wait_for_driver()
        with self._lock:
            object_start = self._object.msg
        result.robot_start_pose = PoseStamped(header=odom.header, pose=odom.pose.pose)
        command = Twist()
        command.linear.x, command.angular.z = goal.twist.linear.x, goal.twist.angular.z
        period = 1.0 / self._rate
        self.get_logger().info(
            f"execute_push: driving {command.linear.x:g} m/s, "
            f"{math.degrees(command.angular.z):g} deg/s for {goal.duration:g} s"
        )
        start = time.monotonic()
        tick = 0
        feedback = ExecutePush.Feedback()
        looked = start
        while (elapsed := time.monotonic() - start) < goal.duration:
            result.elapsed = elapsed
            if handle.is_cancel_requested:
                raise GoalFailedError(R.CANCELED, f"canceled after {elapsed:.2f} s; robot stopped")
            now = time.monotonic()
            with self._lock:
                silent = now - self._odom.received
                latest = self._odom.msg
            if silent > self._odom_timeout and now - looked >= 0.5 * self._odom_timeout:
                # This loop itself was held up: odometry may be waiting in the middleware.
                if self._wait_fresh(self._odom, now - silent, LATE_LOOP_GRACE_S):
                    with self._lock:
                        silent = time.monotonic() - self._odom.received
                        latest = self._odom.msg
                    self.get_logger().warning(
                        f"execute_push: the command loop was held up {now - looked:.2f} s "
                        "(a busy machine); odometry was still coming: driving on",
                        throttle_duration_sec=5.0,
                    )
            looked = time.monotonic()
            if silent > self._odom_timeout:
                msg = f"odom silent for {silent:.2f} s after {elapsed:.2f} s: robot stopped"
                raise GoalFailedError(R.ODOM_SILENT, msg)
            self._cmd.publish(command)
            feedback.elapsed, feedback.odom = elapsed, latest
            handle.publish_feedback(feedback)
            tick += 1
            time.sleep(max(0.0, start + tick * period - time.monotonic()))
        result.elapsed = time.monotonic() - start
        stopped = self._stop()
        if goal.settle_time > 0.0:
            time.sleep(goal.settle_time)
            stopped = time.monotonic()
        self._final_poses(stopped, object_start, result)

    def _final_poses(self, stopped: float, object_start, result) -> None:
        odom = self._wait_fresh(self._odom, stopped, self._odom_timeout)
        if odom is None:
            msg = f"no odometry within {self._odom_timeout:g} s after the stop"
            raise GoalFailedError(R.ODOM_SILENT, msg)
        result.robot_pose = PoseStamped(header=odom.header, pose=odom.pose.pose)
        if object_start is not None:
            final = self._wait_fresh(self._object, stopped, max(1.0, self._odom_timeout))
            if final is not None:
                result.object_pose_known = True
                result.object_start_pose, result.object_pose = object_start, final

    def _wait_for_driver(self) -> None:
        """Wait (at most :data:`RESET_TIMEOUT_S`) until something subscribes to cmd_vel. On a
        chain just started the driver's cmd_vel subscription can be matched after its
        odometry has arrived here, and every command sent before is lost: a demo push once
        ran its whole 4 s without moving the robot."""
        deadline = time.monotonic() + RESET_TIMEOUT_S
        while self._cmd.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                topic = self.get_parameter("cmd_vel_topic").value
                msg = (
                    f"nothing subscribes to {topic} (waited {RESET_TIMEOUT_S:g} s): no driver "
                    "would move the robot"
                )
                raise GoalFailedError(R.FAILED, msg)
            time.sleep(0.02)

    def _stop(self) -> float:
        """Send zero twists; the steady time of the stop."""
        for _ in range(STOP_REPEATS):
            self._cmd.publish(Twist())
        return time.monotonic()

    def _go_to_start(self, start: np.ndarray) -> None:
        with self._lock:
            # Just started (no odometry yet): give the driver's reset service and odometry
            # a moment to be discovered before deciding how to reach the start pose.
            self._lock.wait_for(
                lambda: (
                    self._odom.msg is not None
                    or (self._reset is not None and self._reset.service_is_ready())
                ),
                RESET_TIMEOUT_S,
            )
        if self._reset is not None and self._reset.service_is_ready():
            request = ResetWorld.Request(keep_object=True)
            request.robot_pose = conv.pose_to_msg(start)
            before = time.monotonic()
            done = threading.Event()
            future = self._reset.call_async(request)
            future.add_done_callback(lambda _f: done.set())
            if not done.wait(RESET_TIMEOUT_S):
                self._reset.remove_pending_request(future)
                msg = f"{self._reset.srv_name} did not answer within {RESET_TIMEOUT_S:g} s"
                raise GoalFailedError(R.START_FAILED, msg)
            reply = future.result()
            if not reply.success:
                raise GoalFailedError(R.START_FAILED, f"cannot start there: {reply.message}")
            # The push starts from the new world: wait for its odometry and object pose
            # (stamped at or after the reset's stamp: an old-world message may still arrive
            # after the request went out).
            stamp = conv.time_from_msg(reply.stamp)
            self._wait_fresh(self._odom, before, RESET_TIMEOUT_S, stamp)
            if self._object_topic:
                # Also when none has come yet: on a chain just started, the object topic
                # may be matched later than odometry, and a push begun without the
                # object's start pose cannot report where it went.
                self._wait_fresh(self._object, before, RESET_TIMEOUT_S, stamp)
            return
        with self._lock:
            odom = self._odom.msg
        if odom is None:
            raise GoalFailedError(R.START_FAILED, "no odometry yet: cannot check the start pose")
        here = pose_to_se2(conv.pose_from_msg(odom.pose.pose))
        there = pose_to_se2(start)
        gap = float(np.hypot(*(here[:2] - there[:2])))
        turn = abs(float(wrap_angle(here[2] - there[2])))
        g = self.get_parameter
        if gap > g("start_tolerance").value or turn > g("start_yaw_tolerance").value:
            msg = (
                f"the robot is {gap:.3f} m and {math.degrees(turn):.1f}° from start_pose "
                f"(tolerance {g('start_tolerance').value:g} m, "
                f"{math.degrees(g('start_yaw_tolerance').value):.1f}°) and no reset service "
                "answers: drive it there first"
            )
            raise GoalFailedError(R.START_FAILED, msg)


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run pioneer_push_predictor push_executor``."""
    spin_node(PushExecutor, args, threads=4)
