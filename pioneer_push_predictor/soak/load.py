"""A bounded CPU hog: busy processes that end on their own (pure, no ROS).

:class:`CpuHog` starts ``workers`` child interpreters that spin in a loop until a deadline
— each one stops by itself at ``seconds`` even if this process dies — and stops them all
on exit. Used to measure the node chain with every core busy.

With ``own_sessions`` each worker runs in a session of its own, as the nodes of
``pioneer-push bringup`` do. This matters where the kernel groups CPU time by session
(Linux's autogroup, ``/proc/sys/kernel/sched_autogroup_enabled``): there every session
gets an equal share of a busy machine first, so workers left in the caller's session share
one group's share with the caller (and slow it down) instead of each loading a core as
another program would.
"""

from __future__ import annotations

import math
import subprocess
import sys
from types import TracebackType

from pioneer_push_predictor.soak.errors import SoakError
from pioneer_push_predictor.soak.procstat import cpu_seconds

#: The busy loop each worker runs (``{seconds}`` is filled in).
_LOOP = (
    "import time\nend = time.monotonic() + {seconds}\nwhile time.monotonic() < end:\n    pass\n"
)
#: Seconds a worker may take to stop after SIGTERM before it is killed.
STOP_GRACE_S = 2.0


class CpuHog:
    """``workers`` busy loops for at most ``seconds`` wall seconds; a context manager."""

    def __init__(self, workers: int, seconds: float, own_sessions: bool = False) -> None:
        if workers < 0:
            msg = f"workers must be >= 0, got {workers}"
            raise SoakError(msg)
        if not (math.isfinite(seconds) and seconds > 0.0):
            msg = f"seconds must be a positive bound, got {seconds}"
            raise SoakError(msg)
        self.workers = int(workers)
        self.seconds = float(seconds)
        self.own_sessions = bool(own_sessions)
        self._processes: list[subprocess.Popen] = []

    @property
    def pids(self) -> list[int]:
        return [p.pid for p in self._processes]

    def start(self) -> CpuHog:
        code = _LOOP.format(seconds=repr(self.seconds))
        for _ in range(self.workers):
            self._processes.append(
                subprocess.Popen(
                    [sys.executable, "-c", code],
                    stdin=subprocess.DEVNULL,
                    start_new_session=self.own_sessions,
                )
            )
        return self

    def cpu_seconds(self) -> float:
        """CPU seconds the workers still running have used so far."""
        total = 0.0
        for p in self._processes:
            if p.poll() is None:
                try:
                    total += cpu_seconds(p.pid)
                except SoakError:
                    pass  # ended in between
        return total

    def running(self) -> int:
        """How many workers are still busy."""
        return sum(p.poll() is None for p in self._processes)

    def stop(self) -> None:
        for p in self._processes:
            if p.poll() is None:
                p.terminate()
        for p in self._processes:
            try:
                p.wait(timeout=STOP_GRACE_S)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        self._processes.clear()

    def __enter__(self) -> CpuHog:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()
