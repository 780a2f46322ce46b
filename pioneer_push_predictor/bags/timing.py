"""Pacing recorded messages in wall-clock time: original timing scaled by a rate."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator

from pioneer_push_predictor.bags.errors import BagError
from pioneer_push_predictor.bags.reader import BagMessage

NS_PER_S = 1e9
#: Longest single sleep while waiting for a message's time, so ticks (``/clock``) and
#: a stop request are served promptly.
MAX_SLEEP_S = 0.05


def pace(
    messages: Iterable[BagMessage],
    rate: float = 1.0,
    *,
    tick: Callable[[int], None] | None = None,
    tick_period_s: float = MAX_SLEEP_S,
    now: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
    should_stop: Callable[[], bool] | None = None,
) -> Iterator[BagMessage]:
    """Yield each message when it is due: bag-time gaps divided by ``rate``.

    The first message is due at once, and the schedule of the rest starts when the
    consumer has handled it (asks for the next): the first publish of a topic can take a
    while (type support, a first match), and a clock started before it would make the
    next messages overdue and send them in a burst. While waiting, ``tick(bag_time_ns)``
    is called at least every ``tick_period_s`` with the bag time corresponding to the
    wall clock (a ``/clock`` publisher), and once before each message with its own time.
    When ``should_stop()`` turns true the generator ends, even in the middle of a wait.

    Raises:
        BagError: ``rate`` or ``tick_period_s`` is not positive.
    """
    if not rate > 0:
        msg = f"rate must be > 0, got {rate}"
        raise BagError(msg)
    if not tick_period_s > 0:
        msg = f"tick period must be > 0 s, got {tick_period_s}"
        raise BagError(msg)
    t0_ns: int | None = None
    wall0: float | None = None  # set once the first message has been handled
    for message in messages:
        if t0_ns is None:
            t0_ns = message.timestamp_ns
        elif wall0 is not None:
            due = wall0 + (message.timestamp_ns - t0_ns) / NS_PER_S / rate
            while (left := due - now()) > 0:
                if should_stop is not None and should_stop():
                    return
                sleep(min(left, tick_period_s))
                if tick is not None:
                    elapsed = min(now(), due) - wall0
                    tick(t0_ns + int(elapsed * rate * NS_PER_S))
        if should_stop is not None and should_stop():
            return
        if tick is not None:
            tick(message.timestamp_ns)
        yield message
        if wall0 is None:
            wall0 = now()
