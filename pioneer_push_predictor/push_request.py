"""A push to predict, checked before any work is done (pure core).

:func:`validate_request` turns the raw fields of a ``predict_push`` request into a
:class:`PushRequest`, or raises :class:`RequestError` whose message tells the caller what
to change. The ROS node and the command line share it, so both refuse the same things.
:class:`Status` holds the answer codes of ``PredictPush.Response.status`` (same numbers as
the constants of the service definition); every refusal carries one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.geometry import quat_normalize, quat_rotate
from pioneer_push_predictor.geometry.se3 import FloatArray
from pioneer_push_predictor.robot import LINK_Z_CENTRE, MAX_LINEAR_SPEED, Link


class Status(IntEnum):
    """Outcome of a ``predict_push`` request (``PredictPush.Response.status``)."""

    OK = 0
    NO_OBJECT = 1  # nothing seen on /surface_features yet
    STALE_OBJECT = 2  # the latest object is older than stale_after
    BAD_REQUEST = 3  # a field is invalid
    UNKNOWN_ACTION = 4  # no motion model for this twist
    NO_MODEL = 5  # no model loaded
    NO_FEASIBLE_CONTACT = 6  # no contact the robot can take (or the given one cannot be taken)
    FAILED = 7  # anything else


class RequestError(ValueError):
    """A request that cannot be answered; the message says what to change, ``status`` which
    kind of refusal it is (default :attr:`Status.BAD_REQUEST`)."""

    def __init__(self, message: str, status: Status = Status.BAD_REQUEST) -> None:
        super().__init__(message)
        self.status = Status(status)


@dataclass(frozen=True)
class RequestLimits:
    """What a request may ask for. Documented caps; change them in the node's parameters."""

    max_linear_speed: float = MAX_LINEAR_SPEED  # m/s
    max_angular_speed: float = 1.0  # rad/s (≈ 57°/s; the paper pushes at ±10°/s)
    max_duration: float = 30.0  # s
    max_predictions: int = 100
    default_predictions: int = 10
    max_env_contacts: int = 10
    #: A given link pose must be this close to the bumper's height (m) ...
    link_height_tolerance: float = 0.05
    #: ... and this close to upright (rad): the Pioneer cannot roll or pitch its bumper.
    link_tilt_tolerance: float = math.radians(10.0)


@dataclass(frozen=True)
class PushRequest:
    """A checked request. ``link`` None means "the best query pose over both links";
    ``object_pose`` ``(7,)`` (odom) the caller's own object frame, or None for the node's
    estimate; ``predictor`` a predictor name, "" for the node's default."""

    link: Link | None
    linear_x: float  # m/s, base frame
    angular_z: float  # rad/s, base frame
    duration: float  # s
    num_env_contacts: int
    num_predictions: int
    link_pose: FloatArray | None  # (7,) odom, or None to use the best query pose
    object_pose: FloatArray | None = None  # (7,) odom, or None: the estimate from the shot
    predictor: str = ""


_LINK_NAMES = {"": None, "front": Link.FRONT, "side": Link.SIDE}


def validate_request(
    *,
    link: str,
    linear: ArrayLike,
    angular: ArrayLike,
    duration: float,
    num_env_contacts: int,
    num_predictions: int,
    use_link_pose: bool,
    link_pose: ArrayLike | None,
    use_object_pose: bool = False,
    object_pose: ArrayLike | None = None,
    predictor: str = "",
    limits: RequestLimits = RequestLimits(),
) -> PushRequest:
    """Check every field; raise :class:`RequestError` naming the first bad one."""
    key = link.strip().lower()
    if key not in _LINK_NAMES:
        msg = f"unknown link {link!r}: use 'front', 'side', or '' for the best of both"
        raise RequestError(msg)
    linear = np.asarray(linear, dtype=float)
    angular = np.asarray(angular, dtype=float)
    if not (np.all(np.isfinite(linear)) and np.all(np.isfinite(angular))):
        msg = "action has a non-finite velocity (NaN or inf)"
        raise RequestError(msg)
    if np.any(np.abs(linear[1:]) > 0.0) or np.any(np.abs(angular[:2]) > 0.0):
        msg = (
            "a differential-drive Pioneer can only move with linear.x and angular.z; "
            "set linear.y, linear.z, angular.x and angular.y to 0"
        )
        raise RequestError(msg)
    vx, wz = float(linear[0]), float(angular[2])
    if vx <= 0.0:
        msg = f"action.linear.x is {vx:g} m/s: the bumper pushes forwards, use a value > 0"
        raise RequestError(msg)
    if vx > limits.max_linear_speed:
        msg = f"action.linear.x {vx:g} m/s exceeds the Pioneer's {limits.max_linear_speed:g} m/s"
        raise RequestError(msg)
    if abs(wz) > limits.max_angular_speed:
        msg = f"|action.angular.z| {abs(wz):g} rad/s exceeds {limits.max_angular_speed:g} rad/s"
        raise RequestError(msg)
    if not math.isfinite(duration) or duration <= 0.0:
        msg = f"duration is {duration:g} s: give the seconds the command is held, > 0"
        raise RequestError(msg)
    if duration > limits.max_duration:
        msg = f"duration {duration:g} s exceeds the cap of {limits.max_duration:g} s"
        raise RequestError(msg)
    if num_predictions < 0 or num_predictions > limits.max_predictions:
        msg = f"num_predictions {num_predictions} must be in 0..{limits.max_predictions} (0: 10)"
        raise RequestError(msg)
    if num_env_contacts < 0 or num_env_contacts > limits.max_env_contacts:
        msg = f"num_env_contacts {num_env_contacts} must be in 0..{limits.max_env_contacts}"
        raise RequestError(msg)
    pose = None
    if use_link_pose:
        if key == "":
            msg = "use_link_pose needs link 'front' or 'side' to say which link is at link_pose"
            raise RequestError(msg)
        pose = _check_link_pose(link_pose, limits)
    own_object = _check_object_pose(object_pose) if use_object_pose else None
    name = predictor.strip().lower()
    return PushRequest(
        link=_LINK_NAMES[key],
        linear_x=vx,
        angular_z=wz,
        duration=float(duration),
        num_env_contacts=int(num_env_contacts),
        num_predictions=int(num_predictions) or limits.default_predictions,
        link_pose=pose,
        object_pose=own_object,
        predictor=name,
    )


def _check_object_pose(object_pose: ArrayLike | None) -> FloatArray:
    if object_pose is None:
        msg = "use_object_pose is set but no object_pose was given"
        raise RequestError(msg)
    pose = np.asarray(object_pose, dtype=float)
    if pose.shape != (7,) or not np.all(np.isfinite(pose)):
        msg = "object_pose must be a finite pose [x, y, z, qx, qy, qz, qw]"
        raise RequestError(msg)
    if np.linalg.norm(pose[3:]) < 0.5:
        msg = "object_pose.orientation is not a unit quaternion (norm < 0.5); fill it in"
        raise RequestError(msg)
    pose = pose.copy()
    pose[3:] = quat_normalize(pose[3:])
    return pose


def _check_link_pose(link_pose: ArrayLike | None, limits: RequestLimits) -> FloatArray:
    if link_pose is None:
        msg = "use_link_pose is set but no link_pose was given"
        raise RequestError(msg)
    pose = np.asarray(link_pose, dtype=float)
    if pose.shape != (7,) or not np.all(np.isfinite(pose)):
        msg = "link_pose must be a finite pose [x, y, z, qx, qy, qz, qw]"
        raise RequestError(msg)
    if np.linalg.norm(pose[3:]) < 0.5:
        msg = "link_pose.orientation is not a unit quaternion (norm < 0.5); fill it in"
        raise RequestError(msg)
    pose = pose.copy()
    pose[3:] = quat_normalize(pose[3:])
    if abs(pose[2] - LINK_Z_CENTRE) > limits.link_height_tolerance:
        msg = (
            f"link_pose z = {pose[2]:.3f} m: the robot cannot put its bumper there; the bumper's "
            f"centre is at z = {LINK_Z_CENTRE:.3f} m in odom"
        )
        raise RequestError(msg)
    up = quat_rotate(pose[3:], np.array([0.0, 0.0, 1.0]))
    tilt = math.acos(float(np.clip(up[2], -1.0, 1.0)))
    if tilt > limits.link_tilt_tolerance:
        msg = (
            f"link_pose is tilted by {math.degrees(tilt):.1f}° from upright: the Pioneer cannot "
            "roll or pitch its bumper; give a rotation about z only"
        )
        raise RequestError(msg)
    return pose
