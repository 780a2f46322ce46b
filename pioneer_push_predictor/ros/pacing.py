"""Simulated time that follows a steady clock (pure; used by ``fake_pioneer_driver``).

A stand-in for a robot must not slow down when the computer is busy: a client that times
its commands by the wall clock expects the robot to move for as long as it commanded.
:class:`RealTimePacer` therefore does not advance a fixed chunk per timer tick (a late tick
would be lost for good); each tick asks how far the simulation is behind
``origin + (steady now − origin) × real_time_factor`` and runs that many whole physics
steps, at most ``max_steps`` per tick, so a long stall is caught up over a few ticks
instead of in one burst. What is left is the *lag*. A lag beyond ``drop_after`` simulated
seconds is given up (the origin moves; :attr:`PaceDecision.dropped` says how much), so that
an overloaded machine shows a bounded, reported gap instead of an ever-growing one.

All times are seconds: ``steady`` from a monotonic clock (``time.monotonic``), ``sim`` the
simulation's own time.
"""

from __future__ import annotations

import math
import os
import threading
from dataclasses import dataclass

#: Rounding slack (s) when counting whole steps in an interval.
STEP_EPS = 1e-9


@dataclass(frozen=True)
class PaceDecision:
    """What one tick should do: run ``steps`` physics steps; afterwards the simulation is
    still ``lag`` simulated s behind the clock; ``dropped`` simulated s were given up now."""

    steps: int
    lag: float
    dropped: float = 0.0


class RealTimePacer:
    """Maps a steady clock onto simulated time (see the module docstring).

    ``step``: simulated seconds per physics step (> 0); ``real_time_factor``: simulated s per
    steady s (> 0); ``max_steps``: cap per tick (≥ 1); ``drop_after``: lag (simulated s)
    beyond which the rest is dropped (> 0).
    """

    def __init__(
        self,
        step: float,
        real_time_factor: float = 1.0,
        max_steps: int = 10,
        drop_after: float = 1.0,
    ) -> None:
        if not (math.isfinite(step) and step > 0.0):
            msg = f"step must be > 0 s, got {step}"
            raise ValueError(msg)
        if max_steps < 1:
            msg = f"max_steps must be >= 1, got {max_steps}"
            raise ValueError(msg)
        if not (math.isfinite(drop_after) and drop_after > 0.0):
            msg = f"drop_after must be > 0 s, got {drop_after}"
            raise ValueError(msg)
        self.step = float(step)
        self.max_steps = int(max_steps)
        self.drop_after = float(drop_after)
        self._rtf = self._check_rtf(real_time_factor)
        self._steady0 = 0.0
        self._sim0 = 0.0
        self._started = False
        #: Simulated seconds given up so far (sum of every ``dropped``).
        self.dropped_total = 0.0

    @staticmethod
    def _check_rtf(value: float) -> float:
        if not (math.isfinite(value) and value > 0.0):
            msg = f"real_time_factor must be > 0 to follow the clock, got {value}"
            raise ValueError(msg)
        return float(value)

    @property
    def real_time_factor(self) -> float:
        return self._rtf

    @property
    def started(self) -> bool:
        return self._started

    def anchor(self, steady: float, sim: float) -> None:
        """From now on simulated ``sim`` corresponds to ``steady`` (start, reset, new rate)."""
        self._steady0 = float(steady)
        self._sim0 = float(sim)
        self._started = True

    def set_real_time_factor(self, value: float, steady: float, sim: float) -> None:
        """Change the rate; the simulation continues from ``sim`` at ``steady``."""
        self._rtf = self._check_rtf(value)
        self.anchor(steady, sim)

    def target(self, steady: float) -> float:
        """Simulated time the simulation should have reached at ``steady``."""
        return self._sim0 + (steady - self._steady0) * self._rtf

    def steady_of(self, sim: float) -> float:
        """The steady time at which simulated time ``sim`` is due."""
        return self._steady0 + (sim - self._sim0) / self._rtf

    def advance(self, steady: float, sim: float) -> PaceDecision:
        """How many steps to run now, the simulation being at ``sim``."""
        if not self._started:
            self.anchor(steady, sim)
        behind = self.target(steady) - sim
        steps = min(self.max_steps, max(0, math.floor(behind / self.step + STEP_EPS)))
        lag = max(0.0, behind - steps * self.step)
        dropped = 0.0
        if lag > self.drop_after:
            dropped = lag
            self.dropped_total += lag
            self.anchor(steady, sim + steps * self.step)
            lag = 0.0
        return PaceDecision(steps=steps, lag=lag, dropped=dropped)


def lower_thread_priority(increment: int) -> bool:
    """Raise the calling thread's nice value by ``increment`` (Linux: a thread's own
    priority; other threads of the process keep theirs). A thread that can wait (the fake
    driver's camera) then gives way to one that must keep time (its physics) when the
    process gets less CPU than both want. Lowering needs no privilege; False where the
    system has no per-thread priorities or refuses."""
    if not hasattr(os, "setpriority") or increment <= 0:
        return False
    tid = threading.get_native_id()
    try:
        os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + increment)
    except OSError:
        return False
    return True
