"""A small time-indexed buffer of robot poses (``odom → base_link``), interpolating.

Stands in for ``tf2`` (not on PyPI): poses are kept in stamp order for ``horizon`` seconds;
:meth:`OdomBuffer.lookup` interpolates position linearly and rotation by slerp, and allows
``tolerance`` seconds beyond the ends (holding the nearest pose). Pure numpy, thread-safe.
"""

from __future__ import annotations

import bisect
import threading

import numpy as np
from numpy.typing import ArrayLike

from pioneer_push_predictor.geometry import (
    quat_conjugate,
    quat_from_rotvec,
    quat_multiply,
    quat_normalize,
    quat_to_rotvec,
)
from pioneer_push_predictor.geometry.se3 import FloatArray


class OdomLookupError(LookupError):
    """No pose at the asked stamp (buffer empty, or the stamp is too far outside it)."""


class OdomBuffer:
    """Poses ``(7,)`` ``[x, y, z, qx, qy, qz, qw]`` indexed by stamp (seconds)."""

    def __init__(self, horizon: float = 10.0, tolerance: float = 0.15) -> None:
        self.horizon = horizon
        self.tolerance = tolerance
        self._stamps: list[float] = []
        self._poses: list[FloatArray] = []
        self._lock = threading.Lock()
        self._changed = threading.Condition(self._lock)

    def __len__(self) -> int:
        with self._lock:
            return len(self._stamps)

    @property
    def newest(self) -> float | None:
        with self._lock:
            return self._stamps[-1] if self._stamps else None

    def add(self, stamp: float, pose: ArrayLike) -> None:
        """Insert a pose (out-of-order stamps are fine; an equal stamp replaces)."""
        pose = np.asarray(pose, dtype=np.float64)
        if pose.shape != (7,) or not np.isfinite(pose).all():
            msg = f"odometry pose must be a finite (7,) pose, got {pose}"
            raise ValueError(msg)
        pose = np.concatenate([pose[:3], quat_normalize(pose[3:])])
        with self._changed:
            i = bisect.bisect_left(self._stamps, stamp)
            if i < len(self._stamps) and self._stamps[i] == stamp:
                self._poses[i] = pose
            else:
                self._stamps.insert(i, stamp)
                self._poses.insert(i, pose)
            cut = bisect.bisect_left(self._stamps, self._stamps[-1] - self.horizon)
            del self._stamps[:cut], self._poses[:cut]
            self._changed.notify_all()

    def wait_for(self, stamp: float, timeout: float) -> bool:
        """Block up to ``timeout`` s until a pose at or after ``stamp`` arrived (as tf waits
        for a transform instead of extrapolating); False when none came, and
        :meth:`lookup` then holds the newest pose within ``tolerance``. Waiting only for
        ``stamp − tolerance`` let a shot taken right after the fake driver's reset be
        placed with the robot's pose from before it: the old pose was the newest for a
        moment, within the tolerance, while the new one was still on its way."""
        with self._changed:
            return self._changed.wait_for(
                lambda: bool(self._stamps) and self._stamps[-1] >= stamp, timeout
            )

    def lookup(self, stamp: float) -> FloatArray:
        """The pose at ``stamp``; raises :class:`OdomLookupError` saying why there is none."""
        with self._lock:
            if not self._stamps:
                msg = "no odometry received yet"
                raise OdomLookupError(msg)
            first, last = self._stamps[0], self._stamps[-1]
            if stamp < first - self.tolerance or stamp > last + self.tolerance:
                msg = (
                    f"no odometry at t = {stamp:.3f} s: buffer holds [{first:.3f}, {last:.3f}] s "
                    f"(tolerance {self.tolerance} s)"
                )
                raise OdomLookupError(msg)
            if stamp <= first:
                return self._poses[0].copy()
            if stamp >= last:
                return self._poses[-1].copy()
            i = bisect.bisect_right(self._stamps, stamp)
            t0, t1 = self._stamps[i - 1], self._stamps[i]
            p0, p1 = self._poses[i - 1], self._poses[i]
        s = (stamp - t0) / (t1 - t0)
        return interpolate_pose(p0, p1, s)


def interpolate_pose(p0: ArrayLike, p1: ArrayLike, s: float) -> FloatArray:
    """Pose a fraction ``s`` ∈ [0, 1] from ``p0`` to ``p1``: linear position, slerp rotation."""
    p0 = np.asarray(p0, dtype=np.float64)
    p1 = np.asarray(p1, dtype=np.float64)
    delta = quat_to_rotvec(quat_multiply(quat_conjugate(p0[3:]), p1[3:]))
    q = quat_multiply(p0[3:], quat_from_rotvec(s * delta))
    return np.concatenate([(1.0 - s) * p0[:3] + s * p1[:3], q])
