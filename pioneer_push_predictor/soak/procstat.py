"""What the kernel says about a process (Linux ``/proc``; pure, no ROS)."""

from __future__ import annotations

import os
from pathlib import Path

from pioneer_push_predictor.soak.errors import SoakError

PROC = Path("/proc")


def rss_bytes(pid: int) -> int:
    """Resident set size of ``pid`` (bytes), from ``/proc/<pid>/status`` (``VmRSS``)."""
    path = PROC / str(pid) / "status"
    try:
        text = path.read_text()
    except OSError as err:
        msg = f"cannot read {path}: {err.strerror or err}"
        raise SoakError(msg) from err
    for line in text.splitlines():
        if line.startswith("VmRSS:"):
            value, unit = line.split()[1:3]
            if unit != "kB":
                msg = f"unexpected unit {unit!r} in {path}"
                raise SoakError(msg)
            return int(value) * 1024
    msg = f"{path} has no VmRSS line (a zombie?)"
    raise SoakError(msg)


def cpu_seconds(pid: int) -> float:
    """User + system CPU seconds ``pid`` has used (``/proc/<pid>/stat``)."""

    path = PROC / str(pid) / "stat"
    try:
        text = path.read_text()
    except OSError as err:
        msg = f"cannot read {path}: {err.strerror or err}"
        raise SoakError(msg) from err
    fields = text[text.rindex(")") + 2 :].split()
    ticks = int(fields[11]) + int(fields[12])  # utime, stime (fields 14, 15 of stat)
    return ticks / os.sysconf("SC_CLK_TCK")


def machine_cpu_ticks() -> tuple[int, int]:
    """``(busy, total)`` clock ticks of all cores together since boot (``/proc/stat``; busy
    is everything but idle and I/O wait). Two readings give how busy the machine was."""
    path = PROC / "stat"
    try:
        first = path.read_text().splitlines()[0].split()
    except (OSError, IndexError) as err:
        msg = f"cannot read {path}: {err}"
        raise SoakError(msg) from err
    ticks = [int(v) for v in first[1:9]]  # user nice system idle iowait irq softirq steal
    idle = ticks[3] + ticks[4]
    return sum(ticks) - idle, sum(ticks)


def children_of(pid: int) -> list[int]:
    """Direct children of ``pid`` (from ``/proc/*/stat``)."""
    out = []
    for entry in PROC.iterdir():
        if not entry.name.isdigit():
            continue
        try:
            text = (entry / "stat").read_text()
        except OSError:
            continue
        fields = text[text.rindex(")") + 2 :].split()
        if int(fields[1]) == pid:
            out.append(int(entry.name))
    return sorted(out)


def command_line(pid: int) -> str:
    """The process's command line, arguments separated by spaces ('' if it is gone)."""
    try:
        raw = (PROC / str(pid) / "cmdline").read_bytes()
    except OSError:
        return ""
    return raw.replace(b"\0", b" ").decode(errors="replace").strip()
