"""The time-indexed odometry buffer: interpolation, tolerance, horizon, reasons."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from pioneer_push_predictor.geometry import pose_from_se2, quat_angle
from pioneer_push_predictor.ros.odom_buffer import OdomBuffer, OdomLookupError, interpolate_pose


def test_interpolation_matches_scipy_slerp():
    rng = np.random.default_rng(0)
    q = Rotation.random(2, random_state=1)
    p0 = np.concatenate([rng.normal(size=3), q[0].as_quat()])
    p1 = np.concatenate([rng.normal(size=3), q[1].as_quat()])
    buf = OdomBuffer()
    buf.add(1.0, p0)
    buf.add(2.0, p1)
    slerp = Slerp([1.0, 2.0], q)
    for t in (1.0, 1.25, 1.5, 1.9, 2.0):
        got = buf.lookup(t)
        s = t - 1.0
        np.testing.assert_allclose(got[:3], (1 - s) * p0[:3] + s * p1[:3], atol=1e-12)
        assert quat_angle(got[3:], slerp([t]).as_quat()[0]) < 1e-9


def test_out_of_order_and_tolerance():
    buf = OdomBuffer(tolerance=0.1)
    buf.add(2.0, pose_from_se2([2.0, 0.0, 0.0]))
    buf.add(1.0, pose_from_se2([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(buf.lookup(1.5)[0], 1.5)
    np.testing.assert_allclose(buf.lookup(2.05)[0], 2.0)  # held within tolerance
    with pytest.raises(OdomLookupError, match=r"buffer holds \[1.000, 2.000\]"):
        buf.lookup(2.5)
    with pytest.raises(OdomLookupError, match="no odometry"):
        OdomBuffer().lookup(0.0)


def test_horizon_drops_old_poses_and_bad_poses_raise():
    buf = OdomBuffer(horizon=1.0)
    for t in np.arange(0.0, 5.0, 0.1):
        buf.add(float(t), pose_from_se2([t, 0.0, 0.0]))
    assert len(buf) <= 11
    with pytest.raises(ValueError, match="finite"):
        buf.add(6.0, np.full(7, np.nan))


def test_wait_for_wakes_on_new_odometry():
    buf = OdomBuffer(tolerance=0.0)
    timer = threading.Timer(0.05, lambda: buf.add(3.0, pose_from_se2([0.0, 0.0, 0.0])))
    timer.start()
    assert buf.wait_for(3.0, timeout=5.0)
    assert not buf.wait_for(10.0, timeout=0.01)
    timer.join()


def test_interpolate_pose_ends():
    a, b = pose_from_se2([0.0, 0.0, 0.0]), pose_from_se2([1.0, 1.0, 1.0])
    np.testing.assert_allclose(interpolate_pose(a, b, 0.0), a, atol=1e-12)
    np.testing.assert_allclose(interpolate_pose(a, b, 1.0), b, atol=1e-12)


def test_wait_for_waits_for_the_stamp_itself_not_the_tolerance():
    """A shot stamped at a jump (the fake driver's reset) must get the pose after it: the
    buffer's newest pose, from before the jump, lies within the tolerance, but waiting
    returns only once the pose at the shot's stamp is in."""
    buf = OdomBuffer(tolerance=0.15)
    buf.add(9.9, pose_from_se2([0.0, 0.0, 0.0]))  # the old world's last pose
    timer = threading.Timer(0.05, lambda: buf.add(10.0, pose_from_se2([2.0, 1.0, 0.5])))
    timer.start()
    assert buf.wait_for(10.0, timeout=5.0)
    np.testing.assert_allclose(buf.lookup(10.0), pose_from_se2([2.0, 1.0, 0.5]), atol=1e-12)
    timer.join()
    assert not buf.wait_for(10.1, timeout=0.01)  # none yet: lookup holds the newest
    np.testing.assert_allclose(buf.lookup(10.1), pose_from_se2([2.0, 1.0, 0.5]), atol=1e-12)
