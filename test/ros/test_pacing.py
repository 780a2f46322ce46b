"""The steady-clock pacer of the fake driver: whole steps, a cap per tick, reported lag."""

from __future__ import annotations

import pytest

from pioneer_push_predictor.ros.pacing import RealTimePacer

DT = 0.01


def _run(pacer: RealTimePacer, ticks: list[float]) -> tuple[float, list]:
    sim, decisions = 0.0, []
    for steady in ticks:
        d = pacer.advance(steady, sim)
        sim += d.steps * DT
        decisions.append(d)
    return sim, decisions


def test_late_ticks_are_caught_up_not_lost():
    pacer = RealTimePacer(DT, 1.0, max_steps=10)
    pacer.anchor(100.0, 0.0)
    # 10 ms ticks, but every fifth one comes 35 ms late (a camera render, a busy core).
    ticks, t = [], 100.0
    for k in range(1, 401):
        t += 0.01 + (0.035 if k % 5 == 0 else 0.0)
        ticks.append(t)
    sim, decisions = _run(pacer, ticks)
    wall = ticks[-1] - 100.0
    assert sim == pytest.approx(wall, abs=DT)  # behind by less than one step
    assert max(d.lag for d in decisions) < DT
    assert all(d.dropped == 0.0 for d in decisions)


def test_real_time_factor_scales_simulated_time():
    pacer = RealTimePacer(DT, 2.5, max_steps=100)
    pacer.anchor(0.0, 5.0)
    sim = 5.0
    for k in range(1, 101):
        sim += pacer.advance(k * 0.01, sim).steps * DT
    assert sim - 5.0 == pytest.approx(2.5 * 1.0, abs=DT)
    assert pacer.steady_of(sim) == pytest.approx(1.0, abs=DT / 2.5)


def test_a_stall_is_caught_up_over_several_ticks_within_the_cap():
    pacer = RealTimePacer(DT, 1.0, max_steps=10, drop_after=1.0)
    pacer.anchor(0.0, 0.0)
    sim = 0.0
    d = pacer.advance(0.5, sim)  # half a second without a tick
    assert d.steps == 10 and d.lag == pytest.approx(0.4)
    sim += d.steps * DT
    steps = [d.steps]
    for k in range(1, 10):
        d = pacer.advance(0.5 + 0.01 * k, sim)
        sim += d.steps * DT
        steps.append(d.steps)
    assert max(steps) == 10
    assert sim == pytest.approx(0.59, abs=DT)
    assert d.lag < DT


def test_a_lag_beyond_the_limit_is_dropped_and_reported():
    pacer = RealTimePacer(DT, 1.0, max_steps=10, drop_after=1.0)
    pacer.anchor(0.0, 0.0)
    d = pacer.advance(3.0, 0.0)
    assert d.steps == 10
    assert d.dropped == pytest.approx(2.9)
    assert d.lag == 0.0 and pacer.dropped_total == pytest.approx(2.9)
    # From there on the clock is followed again from the new origin.
    assert pacer.target(3.5) == pytest.approx(0.1 + 0.5)


def test_never_runs_ahead_of_the_clock():
    pacer = RealTimePacer(DT, 1.0)
    pacer.anchor(0.0, 0.0)
    assert pacer.advance(0.0099, 0.0).steps == 0
    assert pacer.advance(0.0100, 0.0).steps == 1
    assert pacer.advance(0.0100, 0.01).steps == 0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"step": 0.0}, "step"),
        ({"step": DT, "real_time_factor": 0.0}, "real_time_factor"),
        ({"step": DT, "max_steps": 0}, "max_steps"),
        ({"step": DT, "drop_after": float("nan")}, "drop_after"),
    ],
)
def test_bad_settings_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        RealTimePacer(**kwargs)
