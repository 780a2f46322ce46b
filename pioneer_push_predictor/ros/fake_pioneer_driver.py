"""``fake_pioneer_driver``: the MuJoCo world behind a Pioneer driver's ROS interface
(docs/interfaces.md).

Subscribes ``cmd_vel`` (Twist, base frame; TwistStamped with ``cmd_vel_stamped``, as
Jazzy's navigation stack sends), publishes ``odom`` (``odom`` → ``base_link``),
``camera/depth/points`` (organized xyz cloud, sensor-data QoS) and ``object/ground_truth``,
serves ``fake_pioneer/reset`` (ResetWorld). Like the RosAria port it zeroes the command
when ``cmd_vel`` is silent for ``cmd_vel_timeout`` s.

Time: physics advances in a steady-clock timer, ``real_time_factor`` simulated seconds per
wall second (0: as fast as possible). With ``publish_clock`` the node publishes ``/clock``
and stamps everything with simulated time (run the other nodes with ``use_sim_time``);
otherwise stamps are wall time. Timeouts and rates are in simulated time.

A bad reset (unknown object, malformed file, NaN pose, robot and object overlapping)
answers ``success: false`` with the reason and leaves the world as it was.
"""

from __future__ import annotations

import numpy as np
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

from pioneer_push_predictor.camera import CameraMount
from pioneer_push_predictor.geometry import make_pose
from pioneer_push_predictor.ros import conversions as conv
from pioneer_push_predictor.ros.pointcloud2 import xyz_to_cloud
from pioneer_push_predictor.ros.spin import spin_node
from pioneer_push_predictor.sim import World, load_object
from pioneer_push_predictor.sim.errors import SimError
from pioneer_push_predictor.sim.world import CONTROL_DT, PENETRATION_TOL

#: Simulated seconds advanced per timer tick when running as fast as possible.
FREE_RUN_CHUNK = 0.05
#: Wall period of the physics timer when running in (scaled) real time.
TICK_PERIOD = 0.01


def _d(text: str, lo: float | None = None, hi: float | None = None) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=text)
    if lo is not None:
        desc.floating_point_range = [FloatingPointRange(from_value=lo, to_value=hi, step=0.0)]
    return desc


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
        self.add_on_set_parameters_callback(self._on_set)

        g = self.get_parameter
        self._frames = (g("odom_frame").value, g("base_frame").value, g("camera_frame").value)
        self._odom_period = 1.0 / g("odom_rate").value
        self._timeout = g("cmd_vel_timeout").value
        rate = g("camera_rate").value
        self._camera_period = 1.0 / rate if rate > 0.0 else float("inf")
        self._friction_range = (g("friction_min").value, g("friction_max").value)
        if self._friction_range[0] > self._friction_range[1]:
            raise ValueError("friction_min must not exceed friction_max")
        mount_values = tuple(float(v) for v in g("camera_mount").value)
        if len(mount_values) != 6:
            raise ValueError("camera_mount must have 6 numbers [x, y, z, roll, pitch, yaw]")
        self._mount = CameraMount(xyz_rpy=mount_values)
        self._rtf = g("real_time_factor").value
        self._publish_clock = g("publish_clock").value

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
        self._next_odom = 0.0
        self._next_camera = 0.0

        group = MutuallyExclusiveCallbackGroup()
        reliable = QoSProfile(depth=10)
        self._odom_pub = self.create_publisher(Odometry, g("odom_topic").value, reliable)
        self._cloud_pub = self.create_publisher(
            PointCloud2, g("cloud_topic").value, qos_profile_sensor_data
        )
        self._truth_pub = self.create_publisher(
            PoseStamped, g("ground_truth_topic").value, reliable
        )
        self._clock_pub = (
            self.create_publisher(ClockMsg, "/clock", 10) if self._publish_clock else None
        )
        stamped = g("cmd_vel_stamped").value
        self.create_subscription(
            TwistStamped if stamped else Twist,
            g("cmd_vel_topic").value,
            self._on_cmd_vel_stamped if stamped else self._on_cmd_vel,
            reliable,
            callback_group=group,
        )
        self.create_service(
            ResetWorld, g("reset_service").value, self._on_reset, callback_group=group
        )
        period = TICK_PERIOD if self._rtf > 0.0 else 0.0
        self._timer = self.create_timer(
            period,
            self._on_tick,
            callback_group=group,
            clock=Clock(clock_type=ClockType.STEADY_TIME),
        )
        self._publish_state(camera=True)

    # ------------------------------------------------------------------ parameters

    def _on_set(self, params) -> SetParametersResult:
        for param in params:
            if param.name in ("odom_rate", "camera_rate", "real_time_factor", "cmd_vel_timeout"):
                continue  # ranges are checked by the descriptors
            return SetParametersResult(
                successful=False, reason=f"{param.name} is read at start-up only"
            )
        return SetParametersResult(successful=True)

    def _make_world(self, name: str) -> World:
        return World(load_object(name), self._friction_range, self._mount)

    # ------------------------------------------------------------------ callbacks

    def _stamp(self):
        if self._publish_clock:
            return conv.time_to_msg(self._sim_time)
        return self.get_clock().now().to_msg()

    def _on_cmd_vel(self, msg: Twist) -> None:
        twist = conv.twist_from_msg(msg)
        if not np.all(np.isfinite(twist)):
            self.get_logger().warning(f"ignoring non-finite cmd_vel {twist.tolist()}")
            return
        self._world.set_command(twist)
        self._last_cmd_time = self._sim_time

    def _on_cmd_vel_stamped(self, msg: TwistStamped) -> None:
        self._on_cmd_vel(msg.twist)

    def _on_tick(self) -> None:
        chunk = FREE_RUN_CHUNK if self._rtf <= 0.0 else TICK_PERIOD * self._rtf
        steps = max(1, round(chunk / CONTROL_DT))
        for _ in range(steps):
            if self._sim_time - self._last_cmd_time > self._timeout:
                self._world.set_command([0.0, 0.0])
            try:
                self._world.step(CONTROL_DT)
            except SimError as err:  # physics blew up: keep the node, report it
                self.get_logger().error(str(err))
                return
            self._sim_time += CONTROL_DT
            if self._clock_pub is not None:
                self._clock_pub.publish(ClockMsg(clock=conv.time_to_msg(self._sim_time)))
            if self._sim_time + 1e-9 >= self._next_odom:
                self._next_odom += self._odom_period
                self._publish_state(camera=False)
            if self._sim_time + 1e-9 >= self._next_camera:
                self._publish_camera()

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
        cloud = self._world.depth_cloud(self._rng)
        self._cloud_pub.publish(xyz_to_cloud(cloud, self._frames[2], self._stamp(), dense=False))

    def _on_reset(self, request: ResetWorld.Request, response: ResetWorld.Response):
        try:
            world = self._reset_world(request)
        except (SimError, ValueError) as err:
            response.success = False
            response.message = str(err)
            return response
        self._world = world
        self._last_cmd_time = -np.inf
        self._next_odom = self._sim_time
        self._publish_state(camera=True)
        response.success = True
        response.message = f"placed {world.spec.name!r} with friction {world.friction:.3f}"
        return response

    def _reset_world(self, request: ResetWorld.Request) -> World:
        """A new world for the request; raises with the reason, touching nothing.
        ``keep_object``: only the robot moves; the object keeps its pose and friction."""
        keep = request.keep_object
        name = request.object or self._world.spec.name
        spec = self._world.spec if keep or name == self._world.spec.name else load_object(name)
        world = World(spec, self._friction_range, self._mount)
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
        friction = request.friction if request.friction > 0.0 else world.sample_friction(rng)
        if keep:
            friction = self._world.friction
        world.place(robot_pose, object_pose, friction)
        _, _, depth = world.contacts()
        if depth > PENETRATION_TOL:
            msg = f"robot and object overlap by {depth * 1000:.1f} mm at these poses"
            raise ValueError(msg)
        self._rng = rng
        return world


def main(args: list[str] | None = None) -> None:
    """Entry point of ``ros2 run pioneer_push_predictor fake_pioneer_driver``."""
    spin_node(FakePioneerDriver, args, threads=4)
