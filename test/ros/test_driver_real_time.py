"""The fake driver keeps real time over DDS, idle and with every core busy.

The driver runs as its own process with the shipped configuration (odom 10 Hz, a camera
shot per second); a client pushes in free space, timed by the wall clock (0.1 m/s at 20 Hz
for 4 s), and compares with the 0.3 m/s² ramp. The same push is repeated with a bounded
busy loop on every core. The machine running the test may be busy with other work too:
the checks are on what the driver controls (distance driven for a wall-timed command,
odometry stamps at 10 Hz, no time given up), not on how fast this process gets scheduled;
the rate at which odometry *arrives* is checked with a margin for that.
"""

from __future__ import annotations

import os
import subprocess

import pytest

rclpy = pytest.importorskip("rclpy")
from pioneer_push_predictor.config import config_files  # noqa: E402
from pioneer_push_predictor.ros.client import ChainClient  # noqa: E402
from pioneer_push_predictor.ros.drive_probe import DriveProbe, ramp_distance  # noqa: E402
from pioneer_push_predictor.ros.processes import node_command  # noqa: E402
from pioneer_push_predictor.soak import CpuHog  # noqa: E402

#: The targets: distance within 2 % of the ramp, odometry at 10 Hz ± 5 %.
DISTANCE_TOL = 0.02
ODOM_HZ = 10.0
ODOM_TOL = 0.05
#: Reception in this process may be late when the machine is loaded: arrivals are checked
#: with twice the margin (a message delayed past the window's end moves 1 of 40).
ARRIVAL_TOL = 0.10
STARTUP_S = 60.0


def test_ramp_model():
    assert ramp_distance(0.1, 4.0) == pytest.approx(0.38333, abs=1e-5)
    assert ramp_distance(0.1, 0.2) == pytest.approx(0.5 * 0.3 * 0.04)


@pytest.fixture
def driver_process():
    process = subprocess.Popen(
        node_command("pioneer_push_predictor.ros.fake_pioneer_driver", config_files(), []),
        start_new_session=True,
    )
    try:
        yield process
    finally:
        process.send_signal(2)
        try:
            process.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def test_free_space_push_follows_the_wall_clock(driver_process):
    context = rclpy.context.Context()
    rclpy.init(context=context)
    client = ChainClient(context, name="real_time_probe", cmd_vel=True, threads=2)
    try:
        probe = DriveProbe(client)
        probe.wait_ready(STARTUP_S)
        idle = probe.push()
        with CpuHog(os.cpu_count() or 2, seconds=40.0) as hog:
            busy = probe.push()
            assert hog.running() == hog.workers, "the CPU hog ended before the push did"
    finally:
        client.close()
        rclpy.shutdown(context=context)
    for name, m in (("idle", idle), ("busy", busy)):
        report = f"{name}: {m.to_dict()}"
        assert float(m.driver.get("dropped", "nan")) == 0.0, report
        assert abs(m.error_at_stop) < DISTANCE_TOL, report
        assert abs(m.error_at_rest) < DISTANCE_TOL, report
        assert m.odom_stamp_rate_hz == pytest.approx(ODOM_HZ, rel=ODOM_TOL), report
        assert m.odom_rate_hz == pytest.approx(ODOM_HZ, rel=ARRIVAL_TOL), report
