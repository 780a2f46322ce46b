"""How well a driver keeps real time: a free-space push timed by the wall clock, over DDS.

:class:`DriveProbe` talks to the driver through its public interface only (``cmd_vel``,
``odom``, ``fake_pioneer/reset``, and the fake driver's ``diagnostics`` if present): it
resets and holds the twist with a :class:`~pioneer_push_predictor.ros.client.ChainClient`
and records every odometry message (with its receive time) on that client's node.
:meth:`DriveProbe.push` places the robot at the origin with an object far enough
ahead to stay clear, holds a forward twist at ``rate_hz`` for ``duration`` wall seconds,
sends a zero twist and waits until the robot rests. It compares the distance driven with
the acceleration-limited ramp of the Pioneer (:func:`ramp_distance`): at the instant the
zero twist was sent (stamps of ``odom``, interpolated) and at rest. It also reports the rate
at which ``odom`` arrived during the push (receive times, wall clock) and the rate its
stamps imply.

Used by the driver's DDS test and by ``bench/bench_driver.py``.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import asdict, dataclass

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.qos import QoSProfile

from pioneer_push_predictor import robot
from pioneer_push_predictor.geometry import make_pose
from pioneer_push_predictor.ros import conversions as conv
from pioneer_push_predictor.ros.client import ChainClient, Service
from pioneer_push_predictor.ros.errors import RosError

#: Longest wait for a service, an answer or the robot coming to rest (s).
TIMEOUT_S = 30.0
#: The robot is at rest when its odometry speed is below this (m/s) ...
REST_SPEED = 1e-4
#: ... for this long (s).
REST_FOR_S = 0.3


def ramp_distance(speed: float, duration: float, accel: float = robot.MAX_LINEAR_ACCEL) -> float:
    """Distance (m) after ``duration`` s of a forward ``speed`` command from rest, the speed
    ramping up at ``accel`` (m/s²): 0.383 m for 0.1 m/s, 4 s, 0.3 m/s²."""
    ramp = speed / accel
    if duration <= ramp:
        return 0.5 * accel * duration**2
    return speed * duration - 0.5 * speed * ramp


@dataclass(frozen=True)
class DriveMeasurement:
    """One free-space push. Distances in m along the start heading; rates in Hz.

    ``commanded_s``: wall s from the first to the zero twist (the client's own timing);
    ``distance_at_stop`` vs ``expected_at_stop`` (the ramp over ``commanded_s``), and
    ``distance_at_rest`` vs ``expected_at_rest`` (``speed × commanded_s``: the ramp down
    gives back what the ramp up cost); ``odom_rate_hz``: messages received per wall second
    during the push; ``odom_stamp_rate_hz``: the rate their stamps imply; ``odom_max_gap_s``:
    the longest wall gap between two receptions; ``driver``: the fake driver's last
    diagnostics values (empty for another driver)."""

    speed: float
    commanded_s: float
    distance_at_stop: float
    expected_at_stop: float
    distance_at_rest: float
    expected_at_rest: float
    odom_rate_hz: float
    odom_stamp_rate_hz: float
    odom_max_gap_s: float
    driver: dict

    @property
    def error_at_stop(self) -> float:
        """Relative error at the stop instant (−0.09: 9 % short)."""
        return self.distance_at_stop / self.expected_at_stop - 1.0

    @property
    def error_at_rest(self) -> float:
        return self.distance_at_rest / self.expected_at_rest - 1.0

    def to_dict(self) -> dict:
        return {**asdict(self), "error_at_stop": self.error_at_stop,
                "error_at_rest": self.error_at_rest}  # fmt: skip


class ProbeError(RosError):
    """The driver did not answer or did not move as it should; the message says why."""


class DriveProbe:
    """The probe on ``client`` (made with ``cmd_vel=True``; it spins its own node)."""

    def __init__(self, client: ChainClient) -> None:
        self.client = client
        node = client.node
        self._lock = threading.Condition()
        self._odom: list[tuple[float, float, float, float, float]] = []
        self._diagnostics: dict = {}
        reliable = QoSProfile(depth=50)
        node.create_subscription(Odometry, "odom", self._on_odom, reliable)
        node.create_subscription(DiagnosticArray, "diagnostics", self._on_diagnostics, reliable)

    def _on_odom(self, msg: Odometry) -> None:
        p = msg.pose.pose.position
        row = (time.monotonic(), conv.time_from_msg(msg.header.stamp), p.x, p.y,
               msg.twist.twist.linear.x)  # fmt: skip
        with self._lock:
            self._odom.append(row)
            self._lock.notify_all()

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.endswith("simulated clock"):
                with self._lock:
                    self._diagnostics = {kv.key: kv.value for kv in status.values}

    @property
    def diagnostics(self) -> dict:
        with self._lock:
            return dict(self._diagnostics)

    def wait_ready(self, timeout: float = TIMEOUT_S) -> None:
        if not self.client.wait_for_server(Service.RESET, timeout):
            msg = f"no fake_pioneer/reset service within {timeout:g} s"
            raise ProbeError(msg)
        self._wait(lambda: len(self._odom) > 0, timeout, "odometry")
        deadline = time.monotonic() + timeout
        while self.client.node.count_subscribers(self.client.names.cmd_vel) == 0:
            if time.monotonic() > deadline:
                raise ProbeError("nobody subscribes to cmd_vel")
            time.sleep(0.05)

    def _wait(self, predicate, timeout: float, what: str) -> None:
        with self._lock:
            if not self._lock.wait_for(predicate, timeout):
                msg = f"no {what} within {timeout:g} s"
                raise ProbeError(msg)

    def reset(self, obj: str = "cylinder", object_x: float = 1.0) -> None:
        """Robot at the origin facing +x, ``obj`` at ``object_x`` m ahead (raises the
        client's :class:`~pioneer_push_predictor.ros.errors.NoAnswerError` or
        :class:`~pioneer_push_predictor.ros.errors.RefusedError`)."""
        self.client.reset(
            obj, make_pose([object_x, 0.0, 0.0]), make_pose([0.0, 0.0, 0.0]),
            friction=0.25, seed=0, timeout=TIMEOUT_S,
        )  # fmt: skip

    def push(self, speed: float = 0.1, duration: float = 4.0, rate_hz: float = 20.0,
             obj: str = "cylinder", object_x: float = 1.0) -> DriveMeasurement:  # fmt: skip
        """Reset, then one push (module docstring)."""
        self.reset(obj, object_x)
        time.sleep(0.5)  # let the reset's state arrive
        with self._lock:
            del self._odom[:]
        self._wait(lambda: len(self._odom) > 0, TIMEOUT_S, "odometry after the reset")
        start_wall = time.monotonic()
        # The window from the first twist to the zero one as they went out: when this
        # process is held up before its first publish, the robot is commanded that much
        # later, and the driver is not to blame for the shorter push.
        start_stamp, stop_stamp = self.client.hold((float(speed), 0.0), duration, rate_hz)
        stop_wall = time.monotonic()
        commanded = stop_stamp - start_stamp
        self._wait_rest(stop_wall)
        with self._lock:
            rows = np.array(self._odom)
        recv, stamps, x, y = rows[:, 0], rows[:, 1], rows[:, 2], rows[:, 3]
        if not (stamps[0] <= start_stamp and stamps[-1] >= stop_stamp):
            msg = "the odometry does not cover the push (stamps out of range)"
            raise ProbeError(msg)
        along = np.hypot(x - x[0], y - y[0])
        at_start = float(np.interp(start_stamp, stamps, along))
        at_stop = float(np.interp(stop_stamp, stamps, along)) - at_start
        at_rest = float(along[-1]) - at_start
        inside = (recv >= start_wall) & (recv <= stop_wall)
        n = int(inside.sum())
        window = stop_wall - start_wall
        s_in = stamps[inside]
        stamp_rate = (len(s_in) - 1) / (s_in[-1] - s_in[0]) if len(s_in) > 1 else 0.0
        gaps = np.diff(recv[(recv >= start_wall - 1.0) & (recv <= stop_wall + 1.0)])
        return DriveMeasurement(
            speed=float(speed),
            commanded_s=commanded,
            distance_at_stop=at_stop,
            expected_at_stop=ramp_distance(speed, commanded),
            distance_at_rest=at_rest,
            expected_at_rest=speed * commanded,
            odom_rate_hz=n / window,
            odom_stamp_rate_hz=float(stamp_rate),
            odom_max_gap_s=float(gaps.max()) if len(gaps) else math.inf,
            driver=self.diagnostics,
        )

    def _wait_rest(self, since: float) -> None:
        deadline = time.monotonic() + TIMEOUT_S
        while time.monotonic() < deadline:
            with self._lock:
                recent = [r for r in self._odom if r[0] >= time.monotonic() - REST_FOR_S]
                later = self._odom and self._odom[-1][0] > since + REST_FOR_S
            if later and recent and all(abs(r[4]) < REST_SPEED for r in recent):
                return
            time.sleep(0.05)
        raise ProbeError(f"the robot did not come to rest within {TIMEOUT_S:g} s")
