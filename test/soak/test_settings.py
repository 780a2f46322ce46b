"""Soak settings: checked, targets scaled; where-the-time-went lines; hog sessions; node env."""

from __future__ import annotations

import os
import time

import pytest

from pioneer_push_predictor.ros.processes import NODE_THREAD_ENV, node_environment
from pioneer_push_predictor.soak import CpuHog, SoakError
from pioneer_push_predictor.soak.report import SoakReport
from pioneer_push_predictor.soak.settings import SoakSettings


def test_targets_scale_with_the_duration_unless_given():
    full = SoakSettings().targets()
    assert (full.min_predict_calls, full.min_resets, full.min_pushes) == (300, 60, 60)
    short = SoakSettings(duration=120.0).targets()
    assert (short.min_predict_calls, short.min_resets, short.min_pushes) == (60, 12, 12)
    given = SoakSettings(duration=20.0, min_calls=3, min_resets=1, min_pushes=0).targets()
    assert (given.min_predict_calls, given.min_resets, given.min_pushes) == (3, 1, 0)


@pytest.mark.parametrize(
    "bad",
    [{"duration": 0.0}, {"duration": float("nan")}, {"clients": 0}, {"hog_workers": -1},
     {"push_duration": -1.0}, {"warm_up": -1}, {"client_period": 0.0}, {"min_calls": -1}],
)  # fmt: skip
def test_bad_settings_are_refused_with_a_reason(bad):
    with pytest.raises(SoakError, match="must be"):
        SoakSettings(**bad)


def test_the_report_says_where_the_time_went():
    r = SoakReport(command="pioneer-push soak", duration_s=60.0, clients=4, hog_workers=2)
    r.load_wall_s = 50.0
    r.cpu_s = {"predictor_node": 25.0, "cpu_hog": 40.0}
    r.compute_times = [0.2, 0.4]
    r.phase("predict", 3.0)
    r.phase("predict", 5.0)
    assert r.cpu_cores() == {"predictor_node": 0.5, "cpu_hog": 0.8}
    text = r.markdown()
    assert "| cpu_hog | 40.0 | 0.80 |" in text and "| predictor_node | 25.0 | 0.50 |" in text
    assert "predict p50 4.00 (max 5.00)" in text and "compute_time" in text
    d = r.to_dict()
    assert d["cpu_cores"]["predictor_node"] == 0.5
    assert d["scenario_phases_s"]["predict"]["n"] == 2


def test_hog_workers_in_sessions_of_their_own_or_in_ours():
    for own in (False, True):
        with CpuHog(1, seconds=20.0, own_sessions=own) as hog:
            (pid,) = hog.pids
            assert (os.getsid(pid) != os.getsid(0)) is own
            time.sleep(0.3)
            assert hog.cpu_seconds() > 0.0
        assert hog.cpu_seconds() == 0.0  # none left running


def test_nodes_get_one_compute_thread_unless_told_otherwise():
    env = node_environment({"PATH": "/bin", "OMP_NUM_THREADS": "4"})
    assert env["OMP_NUM_THREADS"] == "4" and env["PATH"] == "/bin"
    assert all(env[k] == v for k, v in NODE_THREAD_ENV.items() if k != "OMP_NUM_THREADS")
