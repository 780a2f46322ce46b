"""Soak reports: percentiles, drift, targets missed or met, the CPU hog and /proc readings."""

from __future__ import annotations

import math
import os
import time

import pytest

from pioneer_push_predictor.soak import CpuHog, SoakError, cpu_seconds, rss_bytes
from pioneer_push_predictor.soak.report import (
    MB,
    ClockSample,
    SoakReport,
    SoakTargets,
    drift,
    percentiles,
)


def test_percentiles():
    p = percentiles([float(v) for v in range(1, 101)])
    assert p["p50"] == pytest.approx(50.5) and p["p99"] == pytest.approx(99.01)
    assert p["max"] == 100.0 and p["n"] == 100
    assert math.isnan(percentiles([])["p50"])


def test_drift_of_simulated_against_steady_time():
    assert drift(ClockSample(10.0, 10.0), ClockSample(109.0, 110.0)) == pytest.approx(-0.01)
    assert drift(ClockSample(0.0, 0.0), ClockSample(20.0, 10.0), 2.0) == pytest.approx(0.0)
    assert math.isnan(drift(ClockSample(0.0, 5.0), ClockSample(1.0, 5.0)))


def _report(**kwargs) -> SoakReport:
    r = SoakReport(command="pioneer-push soak", duration_s=600.0, clients=4, hog_workers=2,
                   targets=SoakTargets(**kwargs))  # fmt: skip
    r.predict.ok, r.resets.ok, r.pushes.ok = 300, 60, 60
    r.clock = [ClockSample(0.0, 0.0), ClockSample(599.0, 600.0)]
    r.rss_start = {"predictor_node": 200 * MB}
    r.rss_end = {"predictor_node": 240 * MB}
    r.nodes_alive_at_end = {"predictor_node": True}
    return r


def test_targets_met_and_missed():
    good = _report()
    assert good.misses() == []
    assert "all met" in good.markdown()
    bad = _report()
    bad.predict.fail("predict_push: no answer within 30 s")
    bad.rss_end["predictor_node"] = 300 * MB
    bad.nodes_alive_at_end["predictor_node"] = False
    bad.clock[-1] = ClockSample(580.0, 600.0)
    misses = bad.misses()
    assert any("1 failed calls" in m for m in misses)
    assert any("grew by 100.0 MB" in m for m in misses)
    assert any("died" in m for m in misses)
    assert any("drifted -3.33 %" in m for m in misses)
    assert "MISSED" in bad.markdown() and "no answer within 30 s" in bad.markdown()
    d = bad.to_dict()
    assert d["predict_push"]["failed"] == 1 and d["rss_growth_mb"]["predictor_node"] == 100.0


def test_cpu_hog_is_bounded_and_stops():
    with CpuHog(1, seconds=30.0) as hog:
        time.sleep(0.5)
        assert hog.running() == 1
        (pid,) = hog.pids
        assert cpu_seconds(pid) > 0.1
    assert hog.running() == 0
    with CpuHog(1, seconds=0.3) as hog:
        time.sleep(2.0)
        assert hog.running() == 0, "the worker did not stop at its bound"
    with pytest.raises(SoakError, match="positive bound"):
        CpuHog(1, seconds=math.inf)


def test_rss_of_this_process_and_of_none():
    assert rss_bytes(os.getpid()) > 10 * MB
    with pytest.raises(SoakError, match="cannot read"):
        rss_bytes(2**22 + 12345)


def test_machine_ticks_see_a_busy_loop():
    from pioneer_push_predictor.soak import machine_cpu_ticks

    before = machine_cpu_ticks()
    with CpuHog(1, seconds=1.5, own_sessions=True):
        time.sleep(1.2)
    busy, total = (b - a for a, b in zip(before, machine_cpu_ticks(), strict=True))
    cores = os.cpu_count() or 1
    assert total > 0 and busy / total > 0.9 / cores  # at least the loop's core
    r = SoakReport("c", 1.0, 1, 1, load_wall_s=1.0, cpu_s={"cpu_hog": 1.0}, machine_busy=0.975)
    assert "the machine's cores were busy 97.5 % of the time" in r.markdown()
    assert r.to_dict()["machine_busy"] == 0.975
