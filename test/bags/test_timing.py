"""Pacing on a fake clock: gaps scaled by the rate, ticks while waiting, stop mid-wait."""

from __future__ import annotations

import itertools

import pytest

from pioneer_push_predictor.bags import BagError, BagMessage, pace


class FakeClock:
    def __init__(self) -> None:
        self.t = 100.0

    def now(self) -> float:
        return self.t

    def sleep(self, s: float) -> None:
        assert s > 0
        self.t += s


def _messages(times_s):
    return [BagMessage(int(t * 1e9), "/x", "std_msgs/msg/UInt32", b"") for t in times_s]


@pytest.mark.parametrize("rate", [0.5, 1.0, 2.0, 10.0])
def test_messages_are_due_at_scaled_bag_time(rate):
    clock = FakeClock()
    times = [5.0, 5.0, 5.25, 6.0, 9.5]
    seen = [
        (clock.now(), m) for m in pace(_messages(times), rate, now=clock.now, sleep=clock.sleep)
    ]
    assert len(seen) == len(times)
    for (wall, _m), t in zip(seen, times, strict=True):
        assert wall - 100.0 == pytest.approx((t - times[0]) / rate, abs=1e-9)


def test_ticks_carry_bag_time_while_waiting():
    clock = FakeClock()
    ticks = []
    list(
        pace(
            _messages([1.0, 2.0]),
            1.0,
            tick=ticks.append,
            tick_period_s=0.1,
            now=clock.now,
            sleep=clock.sleep,
        )
    )
    assert ticks[0] == 1_000_000_000 and ticks[-1] == 2_000_000_000
    assert len(ticks) >= 11
    assert all(b >= a for a, b in itertools.pairwise(ticks))


def test_should_stop_ends_in_the_middle_of_a_wait():
    clock = FakeClock()
    out = list(
        pace(
            _messages([0.0, 100.0]),
            1.0,
            now=clock.now,
            sleep=clock.sleep,
            should_stop=lambda: clock.now() > 101.0,
        )
    )
    assert len(out) == 1
    assert clock.now() < 102.0


@pytest.mark.parametrize("rate", [0.0, -1.0, float("nan")])
def test_bad_rate_is_refused(rate):
    with pytest.raises(BagError, match="rate must be > 0"):
        list(pace(_messages([0.0]), rate))


def test_the_schedule_starts_when_the_first_message_has_gone_out():
    # A slow first publish (0.3 s) must not make the next messages overdue: they keep
    # their gaps from the moment the first one was handled.
    clock = FakeClock()
    seen = []
    for _m in pace(_messages([0.0, 0.1, 0.2]), 1.0, now=clock.now, sleep=clock.sleep):
        seen.append(clock.now())
        if len(seen) == 1:
            clock.t += 0.3
    assert [s - 100.0 for s in seen] == pytest.approx([0.0, 0.4, 0.5], abs=1e-9)
