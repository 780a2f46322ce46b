"""``fake_pioneer_driver``: the MuJoCo world behind a Pioneer driver's ROS interface
(docs/interfaces.md).

Subscribes ``cmd_vel`` (Twist, base frame; TwistStamped with ``cmd_vel_stamped``, as
Jazzy's navigation stack sends), publishes ``odom`` (``odom`` → ``base_link``),
``camera/depth/points`` (organized xyz cloud, sensor-data QoS) and ``object/ground_truth``,
serves ``fake_pioneer/reset`` (ResetWorld). Like the RosAria port it zeroes the command
when ``cmd_vel`` is silent for ``cmd_vel_timeout`` s.

Time. The physics runs in its own thread (not an executor timer, which comes late
whenever the executor is busy). By default simulated time follows the steady clock ×
``real_time_factor``: every 10 ms tick runs as many 10 ms physics steps as the clock has
advanced since the last one (:class:`~pioneer_push_predictor.ros.pacing.RealTimePacer`; at
most 0.1 s × the factor per tick, so a stall is caught up over a few ticks). A busy
machine or a late tick therefore does not shorten a push timed by the wall clock. If the
simulation still falls behind it says so (a throttled warning with the lag); a lag beyond
1 s × the factor is given up and reported as an error. Stamps are the wall time at which
each simulated instant was due, so odometry and clouds of the same instant agree. A
command takes effect at the simulated instant the middleware received it. The camera
renders (tens of ms of ray casting per 640×480 shot) in a thread of its own, at a lower
priority than the physics (``CAMERA_NICE``), on a snapshot of the state, so a render never
holds up the physics and odometry; a shot that falls due while the previous one still waits
replaces it (counted as skipped).

``real_time_factor`` 0 runs as fast as possible. With ``publish_clock`` the node publishes
``/clock`` and stamps everything with simulated time (run the other nodes with
``use_sim_time``); then each tick advances a fixed ``10 ms × real_time_factor`` and shots
render inside the tick: simulated time runs as fast as asked or as the machine allows,
whichever is slower. Timeouts and rates are in simulated time. ``diagnostics``
(DiagnosticArray, 1 Hz) reports simulated vs steady time, the lag, time given up and
camera shots skipped. ``odom_rate``, ``camera_rate``, ``cmd_vel_timeout`` and
``real_time_factor`` may be changed while running.

A bad reset (unknown object, malformed file, NaN pose, robot and object overlapping)
answers ``success: false`` with the reason and leaves the world as it was.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections import deque
from dataclasses import dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Twist, TwistStamped
from nav_msgs.msg import Odometry
from pioneer_push_predictor_interfaces.srv import ResetWorld
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Header

from pioneer_push_predictor.camera import CameraMount
from pioneer_push_predictor.geometry import make_pose
from pioneer_push_predictor.ros import conversions as conv
from pioneer_push_predictor.ros.pacing import RealTimePacer, lower_thread_priority
from pioneer_push_predictor.ros.pointcloud2 import xyz_to_cloud
from pioneer_push_predictor.ros.spin import spin_node
from pioneer_push_predictor.sim import World, load_object
from pioneer_push_predictor.sim.errors import SimError
from pioneer_push_predictor.sim.hidden import HiddenParams, WorldKind, resolve_world
from pioneer_push_predictor.sim.world import CONTROL_DT, PENETRATION_TOL

#: Simulated seconds advanced per timer tick when running as fast as possible.
FREE_RUN_CHUNK = 0.05
#: Wall period of the physics timer when running in (scaled) real time.
TICK_PERIOD = 0.01
#: Most wall time one tick may catch up (× real_time_factor simulated s).
MAX_CATCH_UP_S = 0.1
#: A lag above this (wall s) after a tick is reported (throttled) ...
LAG_WARN_S = 0.1
#: ... and above this (wall s) it is given up: simulated time jumps, reported as an error.
LAG_DROP_S = 1.0
#: Seconds between two log lines of one kind (lag, dropped time, physics errors).
LOG_THROTTLE_S = 5.0
#: A cmd_vel callback this late (s) after the middleware received the message is taken as
#: arriving now (the receive stamp is then not trusted).
MAX_CALLBACK_DELAY_S = 0.5
#: Longest wait (s) for the physics thread or a render to finish when the node is destroyed.
STOP_TIMEOUT_S = 5.0
#: Wall period of the diagnostics message (s).
DIAGNOSTICS_PERIOD = 1.0
#: Nice increment of the camera thread: within the driver's process the physics thread (and
#: so odometry) goes first when the machine is too busy for both (a shot may come late, the
#: robot's clock may not).
CAMERA_NICE = 10


def _d(text: str, lo: float | None = None, hi: float | None = None) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=text)
    if lo is not None:
        desc.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
    return desc


@dataclass(frozen=True)
class _Shot:
    """A camera shot to render: the world and its state at ``sim_time``, stamped ``stamp``."""

    world: World
    state: np.ndarray
    rng: np.random.Generator
    stamp: object  # builtin_interfaces/Time


@dataclass
class ClockStats:
    """The simulated clock against the steady clock (for diagnostics and tests).

    ``sim_time`` / ``steady_time``: s since the node started; ``lag``: simulated s behind
    after the last tick; ``max_lag``: the largest since start; ``dropped``: simulated s given
    up; ``steps``: physics steps run; ``shots`` / ``shots_skipped``: camera shots published /
    replaced before they were rendered."""

    sim_time: float = 0.0
    steady_time: float = 0.0
    lag: float = 0.0
    max_lag: float = 0.0
    dropped: float = 0.0
    steps: int = 0
    shots: int = 0
    shots_skipped: int = 0


class FakePioneerDriver(Node):
    """A Pioneer 3-DX driver whose robot is the MuJoCo world."""

    def __init__(self, **kwargs) -> None:
        super().__init__("fake_pioneer_driver", **kwargs)
        p = self.declare_parameter
        p("cmd_vel_topic", "cmd_vel", _d("Twist commands (base_link)"))
        p("cmd_vel_stamped", False, _d("cmd_vel is geometry_msgs/TwistStamped, not Twist"))
        p("odom_topic", "odom", _d("nav_msgs/Odometry output"))
        p("cloud_topic", "camera/depth/points", _d("organized depth cloud output"))
        p("ground_truth_topic", "object/ground_truth", _d("true object pose (odom)"))
        p("reset_service", "fake_pioneer/reset", _d("ResetWorld service name"))
        p("diagnostics_topic", "diagnostics", _d("DiagnosticArray of the simulated clock"))
        p("odom_frame", "odom", _d("odometry frame"))
        p("base_frame", "base_link", _d("robot base frame"))
        p("camera_frame", "camera_depth_optical_frame", _d("frame of the cloud"))
        p("odom_rate", 10.0, _d("odometry rate (Hz, simulated time)", 0.1, 1000.0))
        p("cmd_vel_timeout", 0.6, _d("zero the command after this silence (s)", 0.01, 60.0))
        p("camera_rate", 1.0, _d("cloud rate (Hz); 0: only after resets", 0.0, 30.0))
        p("friction_min", 0.15, _d("low end of sampled friction", 0.01, 2.0))
        p("friction_max", 0.35, _d("high end of sampled friction", 0.01, 2.0))
        p("real_time_factor", 1.0, _d("simulated s per wall s; 0 = free run", 0.0, 1000.0))
        p("publish_clock", False, _d("publish /clock and stamp with simulated time"))
        p("camera_mount", list(CameraMount().xyz_rpy), _d("base_link → camera body [x y z r p y]"))
        p("object", "training_cube", _d("initial object: library name or file"))
        p("object_pose", [1.0, 0.0, 0.0], _d("initial object pose [x, y, yaw] (odom)"))
        p("seed", 0, _d("seed of the initial world"))
        p(
            "world",
            "nominal",
            _d(
                "hidden physics: nominal, perturbed (per-reset mass, "
                "centre of mass, frictions, softness; noisier camera) or a world file (.yaml)"
            ),
        )

        g = self.get_parameter
        self._frames = (g("odom_frame").value, g("base_frame").value, g("camera_frame").value)
        self._odom_period = 1.0 / g("odom_rate").value
        self._timeout = g("cmd_vel_timeout").value
        self._camera_period = self._period_of(g("camera_rate").value)
        self._friction_range = (g("friction_min").value, g("friction_max").value)
        if self._friction_range[0] > self._friction_range[1]:
            raise ValueError("friction_min must not exceed friction_max")
        mount_values = tuple(float(v) for v in g("camera_mount").value)
        if len(mount_values) != 6:
            raise ValueError("camera_mount must have 6 numbers [x, y, z, roll, pitch, yaw]")
        self._mount = CameraMount(xyz_rpy=mount_values)
        self._rtf = g("real_time_factor").value
        self._world_physics = resolve_world(g("world").value)
        self._publish_clock = g("publish_clock").value
        #: Simulated time follows the steady clock (else: fixed chunks per tick, as fast as
        #: the machine allows).
        self._paced = self._rtf > 0.0 and not self._publish_clock
        self._pacer = (
            RealTimePacer(CONTROL_DT, self._rtf, self._max_steps(self._rtf),
                          LAG_DROP_S * self._rtf)
            if self._paced else None
        )  # fmt: skip

        x, y, yaw = (float(v) for v in g("object_pose").value)
        self._world = self._make_world(g("object").value)
        self._rng = np.random.default_rng(g("seed").value)
        self._world.place(
            make_pose([0.0, 0.0, 0.0]),
            np.r_[x, y, 0.0, 0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)],
            self._world.sample_friction(self._rng),
        )
        self._sim_time = 0.0  # monotonic across resets (the world's own clock restarts)
        self._last_cmd_time = -np.inf
        self._commanded = False  # a command is in force (the timeout has not zeroed it)
        self._next_odom = 0.0
        self._next_camera = 0.0
        self._commands: deque[tuple[float | None, np.ndarray]] = deque()
        self._commands_lock = threading.Lock()
        #: Held by a physics tick and while a reset swaps the world.
        self._physics_lock = threading.Lock()
        self._shot: _Shot | None = None
        self._shot_lock = threading.Condition()
        #: Held while a shot renders or diagnostics publish (so destroy_node can wait).
        self._render_busy = threading.Lock()
        self._steady_start = time.monotonic()
        self._ticking = False
        if self._pacer is not None:
            self._pacer.anchor(self._steady_start, 0.0)
        self._tick_steady = self._steady_start
        self._tick_ros_ns = self.get_clock().now().nanoseconds
        #: The simulated clock against the steady one (see :class:`ClockStats`).
        self.stats = ClockStats()

        reset = MutuallyExclusiveCallbackGroup()
        commands = MutuallyExclusiveCallbackGroup()
        diagnostics = MutuallyExclusiveCallbackGroup()
        reliable = QoSProfile(depth=10)
        self._odom_pub = self.create_publisher(Odometry, g("odom_topic").value, reliable)
        self._cloud_pub = self.create_publisher(
            PointCloud2, g("cloud_topic").value, qos_profile_sensor_data
        )
        self._truth_pub = self.create_publisher(
            PoseStamped, g("ground_truth_topic").value, reliable
        )
        self._diag_pub = self.create_publisher(
            DiagnosticArray, g("diagnostics_topic").value, reliable
        )
        self._clock_pub = (
            self.create_publisher(ClockMsg, "/clock", 10) if self._publish_clock else None
        )
        stamped = g("cmd_vel_stamped").value
        self.create_subscription(
            TwistStamped if stamped else Twist,
            g("cmd_vel_topic").value,
            # rclpy hands a two-argument callback the message info too; its stubs omit that.
            self._on_cmd_vel_stamped if stamped else self._on_cmd_vel,  # type: ignore[arg-type]
            reliable,
            callback_group=commands,
        )
        self.create_service(
            ResetWorld, g("reset_service").value, self._on_reset, callback_group=reset
        )
        self.create_timer(DIAGNOSTICS_PERIOD, self._publish_diagnostics,
                          callback_group=diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))  # fmt: skip
        self.add_on_set_parameters_callback(self._on_set)
        self._stop = threading.Event()
        # Shots render in a thread of their own at a lower priority (CAMERA_NICE), on a
        # snapshot of the state: on a machine too busy for both, a render must not hold up
        # the physics thread (odometry silent for half a second stops push_executor).
        self._camera = threading.Thread(target=self._run_camera, name="camera", daemon=True)
        if self._paced:
            self._camera.start()
        self._publish_state(camera=True)
        # The physics runs in its own thread, not in an executor timer: a 100 Hz rclpy timer
        # costs ~4 ms of executor work per tick and comes late whenever the executor is busy.
        self._physics = threading.Thread(target=self._run_physics, name="physics", daemon=True)
        self._physics.start()

    def destroy_node(self) -> None:
        """Stop the physics thread and wait for a shot being rendered, then destroy the node
        (an executor's shutdown does not wait for running callbacks)."""
        self._stop.set()
        with self._shot_lock:
            self._shot_lock.notify_all()
        for thread in (self._physics, self._camera):
            if thread.is_alive() and thread is not threading.current_thread():
                thread.join(timeout=STOP_TIMEOUT_S)
        with self._physics_lock:  # a reset in progress has published
            pass
        got = self._render_busy.acquire(timeout=STOP_TIMEOUT_S)
        try:
            super().destroy_node()
        finally:
            if got:
                self._render_busy.release()

    # ------------------------------------------------------------------ parameters

    @staticmethod
    def _period_of(rate: float) -> float:
        return 1.0 / rate if rate > 0.0 else float("inf")

    @staticmethod
    def _max_steps(rtf: float) -> int:
        return max(1, math.ceil(MAX_CATCH_UP_S * rtf / CONTROL_DT - 1e-9))

    def _on_set(self, params) -> SetParametersResult:
        updates = {}
        for param in params:
            if param.name not in ("odom_rate", "camera_rate", "real_time_factor",
                                  "cmd_vel_timeout"):  # fmt: skip
                return SetParametersResult(
                    successful=False, reason=f"{param.name} is read at start-up only"
                )
            if param.name == "real_time_factor" and (param.value > 0.0) != (self._rtf > 0.0):
                return SetParametersResult(
                    successful=False,
                    reason="real_time_factor cannot switch between 0 (free run) and > 0 while "
                    "running; restart the node",
                )
            updates[param.name] = param.value  # ranges are checked by the descriptors
        with self._physics_lock:
            if "odom_rate" in updates:
                self._odom_period = 1.0 / updates["odom_rate"]
            if "camera_rate" in updates:
                self._camera_period = self._period_of(updates["camera_rate"])
                self._next_camera = self._sim_time + min(self._camera_period, 1e9)
            if "cmd_vel_timeout" in updates:
                self._timeout = updates["cmd_vel_timeout"]
            if "real_time_factor" in updates:
                self._rtf = updates["real_time_factor"]
                if self._pacer is not None:
                    self._pacer.max_steps = self._max_steps(self._rtf)
                    self._pacer.drop_after = LAG_DROP_S * self._rtf
                    self._pacer.set_real_time_factor(self._rtf, time.monotonic(), self._sim_time)
        return SetParametersResult(successful=True)

    def _make_world(self, name: str) -> World:
        return World(
            load_object(name), self._friction_range, self._mount, world=self._world_physics
        )

    # ------------------------------------------------------------------ time

    def _stamp(self):
        """The stamp of the current simulated instant (see the module docstring)."""
        if self._publish_clock:
            return conv.time_to_msg(self._sim_time)
        if self._pacer is None:
            return self.get_clock().now().to_msg()
        due = self._pacer.steady_of(self._sim_time)
        ns = self._tick_ros_ns - round((self._tick_steady - due) * 1e9)
        return conv.time_to_msg(ns * 1e-9)

    def _read_clocks(self) -> float:
        self._tick_steady = time.monotonic()
        self._tick_ros_ns = self.get_clock().now().nanoseconds
        return self._tick_steady

    # ------------------------------------------------------------------ callbacks

    def _on_cmd_vel(self, msg: Twist, info: dict) -> None:
        twist = conv.twist_from_msg(msg)
        if not np.all(np.isfinite(twist)):
            self.get_logger().warning(
                f"ignoring non-finite cmd_vel {twist.tolist()}",
                throttle_duration_sec=LOG_THROTTLE_S,
            )
            return
        # Paced: the simulated instant the middleware received it (a busy executor may run
        # this callback late); else "the next step".
        due = None
        if self._pacer is not None:
            steady = time.monotonic()
            waited = 0.0
            received = info.get("received_timestamp", 0) if isinstance(info, dict) else 0
            if received:
                waited = (self.get_clock().now().nanoseconds - received) * 1e-9
                waited = waited if 0.0 <= waited <= MAX_CALLBACK_DELAY_S else 0.0
            due = self._pacer.target(steady - waited)
        with self._commands_lock:
            self._commands.append((due, twist))

    def _apply_commands(self) -> None:
        """Commands due by the step that starts now take effect."""
        horizon = self._sim_time + 0.5 * CONTROL_DT
        with self._commands_lock:
            while self._commands and (
                self._commands[0][0] is None or self._commands[0][0] <= horizon
            ):
                _, twist = self._commands.popleft()
                self._world.set_command(twist)
                self._last_cmd_time = self._sim_time
                self._commanded = True

    def _run_physics(self) -> None:
        period = TICK_PERIOD if self._rtf > 0.0 else 0.0
        next_tick = time.monotonic()
        while not self._stop.is_set() and self.context.ok():
            try:
                with self._physics_lock:
                    self._on_tick()
            except Exception as err:  # the thread must not die silently
                if self._stop.is_set() or not self.context.ok():
                    return  # shutting down: publishers may be gone
                self.get_logger().error(
                    f"physics tick failed: {type(err).__name__}: {err}",
                    throttle_duration_sec=LOG_THROTTLE_S,
                )
            next_tick = max(next_tick + period, time.monotonic() - period)
            self._stop.wait(max(0.0, next_tick - time.monotonic()))

    def _on_cmd_vel_stamped(self, msg: TwistStamped, info: dict) -> None:
        self._on_cmd_vel(msg.twist, info)

    def _on_tick(self) -> None:
        steady = self._read_clocks()
        if self._pacer is None:
            chunk = FREE_RUN_CHUNK if self._rtf <= 0.0 else TICK_PERIOD * self._rtf
            steps = max(1, round(chunk / CONTROL_DT))
        else:
            if not self._ticking:  # start-up took its time: follow the clock from here
                self._pacer.anchor(steady, self._sim_time)
                self._ticking = True
            decision = self._pacer.advance(steady, self._sim_time)
            steps = decision.steps
            self._report_lag(decision.lag, decision.dropped)
            if decision.dropped > 0.0:  # queued commands move with the clock's new origin
                with self._commands_lock:
                    self._commands = deque(
                        (None if due is None else due - decision.dropped, twist)
                        for due, twist in self._commands
                    )
        for _ in range(steps):
            self._apply_commands()
            if self._commanded and self._sim_time - self._last_cmd_time > self._timeout:
                self._world.set_command([0.0, 0.0])
                self._commanded = False
            try:
                self._world.step(CONTROL_DT)
            except SimError as err:  # physics blew up: keep the node, report it
                self.get_logger().error(str(err), throttle_duration_sec=LOG_THROTTLE_S)
                return
            self._sim_time += CONTROL_DT
            self.stats.steps += 1
            if self._clock_pub is not None:
                self._clock_pub.publish(ClockMsg(clock=conv.time_to_msg(self._sim_time)))
            if self._sim_time + 1e-9 >= self._next_odom:
                self._next_odom += self._odom_period
                if self._next_odom <= self._sim_time:  # the rate was raised: no burst
                    self._next_odom = self._sim_time + self._odom_period
                self._publish_state(camera=False)
            if self._sim_time + 1e-9 >= self._next_camera:
                self._publish_camera()
        self.stats.sim_time = self._sim_time
        self.stats.steady_time = steady - self._steady_start

    def _report_lag(self, lag: float, dropped: float) -> None:
        stats = self.stats
        stats.lag = lag
        stats.max_lag = max(stats.max_lag, lag)
        rtf = self._rtf
        if dropped > 0.0:
            stats.dropped += dropped
            self.get_logger().error(
                f"the simulation fell {dropped / rtf:.2f} s (wall) behind the steady clock × "
                f"real_time_factor {rtf:g} and gave that time up (in total "
                f"{stats.dropped:.2f} simulated s): this machine cannot run it in real time; "
                "lower real_time_factor or the load",
                throttle_duration_sec=LOG_THROTTLE_S,
            )
        elif lag / rtf > LAG_WARN_S:
            self.get_logger().warning(
                f"the simulation is {1000.0 * lag / rtf:.0f} ms (wall) behind the steady clock "
                f"× real_time_factor {rtf:g}; catching up at most {MAX_CATCH_UP_S * 1000:.0f} "
                "ms per tick (the machine is busy)",
                throttle_duration_sec=LOG_THROTTLE_S,
            )

    def _publish_state(self, camera: bool) -> None:
        odom, base, _ = self._frames
        stamp = self._stamp()
        self._odom_pub.publish(
            conv.odometry_to_msg(
                self._world.robot_pose(), self._world.robot_twist(), odom, base, stamp
            )
        )
        self._truth_pub.publish(conv.pose_stamped_to_msg(self._world.object_pose(), odom, stamp))
        if camera:
            self._publish_camera()

    def _publish_camera(self) -> None:
        self._next_camera = self._sim_time + self._camera_period
        shot = _Shot(self._world, self._world.snapshot(), self._rng, self._stamp())
        if not self._paced:  # simulated time waits for the shot (as fast as the machine can)
            self._render(shot)
            return
        with self._shot_lock:
            if self._shot is not None:
                self.stats.shots_skipped += 1
            self._shot = shot
            self._shot_lock.notify_all()

    def _run_camera(self) -> None:
        """The camera thread: renders the latest shot due, at :data:`CAMERA_NICE`."""
        lower_thread_priority(CAMERA_NICE)
        while True:
            with self._shot_lock:
                self._shot_lock.wait_for(lambda: self._shot is not None or self._stop.is_set())
                shot, self._shot = self._shot, None
            if shot is None:  # stopping
                return
            with self._render_busy:
                if self._stop.is_set() or not self.context.ok():
                    return
                try:
                    self._render(shot)
                except Exception as err:  # the thread must not die silently
                    if self._stop.is_set() or not self.context.ok():
                        return  # shutting down: the publisher may be gone
                    self.get_logger().error(
                        f"camera shot failed: {type(err).__name__}: {err}",
                        throttle_duration_sec=LOG_THROTTLE_S,
                    )

    def _render(self, shot: _Shot) -> None:
        try:
            cloud = shot.world.depth_cloud(shot.rng, state=shot.state)
        except SimError as err:
            self.get_logger().error(f"no camera shot: {err}", throttle_duration_sec=LOG_THROTTLE_S)
            return
        self._cloud_pub.publish(xyz_to_cloud(cloud, self._frames[2], shot.stamp, dense=False))
        self.stats.shots += 1

    def _publish_diagnostics(self) -> None:
        s = self.stats
        rtf = self._rtf
        if self._pacer is None:
            level, text = DiagnosticStatus.OK, "simulated time as fast as asked (not paced)"
        elif s.lag / rtf > LAG_WARN_S:
            level, text = DiagnosticStatus.WARN, f"{1000.0 * s.lag / rtf:.0f} ms behind"
        else:
            level, text = DiagnosticStatus.OK, "following the steady clock"
        values = {
            "sim_time": f"{s.sim_time:.6f}",
            "steady_time": f"{s.steady_time:.6f}",
            "real_time_factor": f"{rtf:g}",
            "paced": str(self._pacer is not None).lower(),
            "lag": f"{s.lag:.6f}",
            "max_lag": f"{s.max_lag:.6f}",
            "dropped": f"{s.dropped:.6f}",
            "steps": str(s.steps),
            "shots": str(s.shots),
            "shots_skipped": str(s.shots_skipped),
        }
        status = DiagnosticStatus(
            level=level, name=f"{self.get_name()}: simulated clock", message=text,
            hardware_id="mujoco",
            values=[KeyValue(key=k, value=v) for k, v in values.items()],
        )  # fmt: skip
        header = Header(stamp=self.get_clock().now().to_msg())
        with self._render_busy:
            if not self._stop.is_set():
                self._diag_pub.publish(DiagnosticArray(header=header, status=[status]))

    def _on_reset(self, request: ResetWorld.Request, response: ResetWorld.Response):
        # The new world is built under the physics lock: while it compiles (tens of ms) the
        # old world must not publish, else odometry and ground truth stamped after the
        # caller's request still showed the old world (a caller reading the first state
        # stamped after its request got the pre-reset poses).
        with self._physics_lock:
            try:
                world, rng = self._reset_world(request)
            except (SimError, ValueError) as err:
                response.success = False
                response.message = str(err)
                return response
            if self._stop.is_set():
                response.success = False
                response.message = "the driver is shutting down"
                return response
            steady = self._read_clocks()
            with self._commands_lock:
                self._commands.clear()  # commands for the old world
            self._world = world
            self._rng = rng
            self._last_cmd_time = -np.inf
            # The reset takes one control step of the driver's clock, so that the new
            # world's first stamp is later than every stamp of the old world (the
            # response's stamp: what a caller waits for).
            self._sim_time += CONTROL_DT
            if self._pacer is not None:
                # The new world starts at rest now: skip the lag instead of simulating it.
                self._sim_time = max(self._sim_time, self._pacer.target(steady))
                self._pacer.anchor(steady, self._sim_time)
            if self._clock_pub is not None:
                self._clock_pub.publish(ClockMsg(clock=conv.time_to_msg(self._sim_time)))
            self._next_odom = self._sim_time
            response.stamp = self._stamp()
            self._publish_state(camera=True)
        response.success = True
        response.message = f"placed {world.spec.name!r} with friction {world.friction:.3f}"
        return response

    def _reset_world(self, request: ResetWorld.Request) -> tuple[World, np.random.Generator]:
        """A new world for the request and its generator; raises with the reason, touching
        nothing. ``keep_object``: only the robot moves; the object keeps its pose and
        friction."""
        keep = request.keep_object
        name = request.object or self._world.spec.name
        spec = self._world.spec if keep or name == self._world.spec.name else load_object(name)
        world = World(spec, self._friction_range, self._mount, world=self._world_physics)
        robot_pose = conv.pose_from_msg(request.robot_pose)
        object_pose = conv.pose_from_msg(request.object_pose)
        if keep:
            object_pose = self._world.object_pose()
        for what, pose in (("robot_pose", robot_pose), ("object_pose", object_pose)):
            if not np.all(np.isfinite(pose)):
                msg = f"{what} holds non-finite values: {pose.tolist()}"
                raise ValueError(msg)
            if np.linalg.norm(pose[3:]) < 1e-9:
                pose[3:] = [0.0, 0.0, 0.0, 1.0]  # an all-zero quaternion means "no rotation"
        rng = np.random.default_rng(request.seed)
        if keep:
            hidden = self._world.hidden
        elif world.kind is WorldKind.PERTURBED:
            hidden = world.sample_hidden(rng)
            if request.friction > 0.0:
                hidden = dataclasses.replace(hidden, ground_friction=request.friction)
        else:
            friction = request.friction if request.friction > 0.0 else world.sample_friction(rng)
            hidden = HiddenParams.nominal(friction)
        world.place(robot_pose, object_pose, hidden)
        _, _, depth = world.contacts()
        if depth > PENETRATION_TOL:
            msg = f"robot and object overlap by {depth * 1000:.1f} mm at these poses"
            raise ValueError(msg)
        return world, rng


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run pioneer_push_predictor fake_pioneer_driver``."""
    spin_node(FakePioneerDriver, args, threads=4)
