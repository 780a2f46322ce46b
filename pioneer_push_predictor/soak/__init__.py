"""Reliability helpers without ROS: a bounded CPU hog, process statistics, soak reports."""

from pioneer_push_predictor.soak.errors import SoakError
from pioneer_push_predictor.soak.load import CpuHog
from pioneer_push_predictor.soak.procstat import (
    children_of,
    command_line,
    cpu_seconds,
    machine_cpu_ticks,
    rss_bytes,
)

__all__ = [
    "CpuHog",
    "SoakError",
    "children_of",
    "command_line",
    "cpu_seconds",
    "machine_cpu_ticks",
    "rss_bytes",
]
