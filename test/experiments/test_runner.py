"""run_jobs: order, options, and what happens without Ray."""

from __future__ import annotations

import sys

import pytest

from pioneer_push_predictor.experiments import (
    Backend,
    ExperimentError,
    RunOptions,
    run_jobs,
    worker_cache,
)


def test_results_come_in_job_order_on_processes():
    jobs = list(range(17))
    assert run_jobs(abs, [-j for j in jobs], RunOptions(workers=2)) == jobs
    assert run_jobs(abs, [-3, 4], RunOptions(workers=1)) == [3, 4]
    assert run_jobs(abs, []) == []


def test_worker_cache_is_cleared_after_a_run():
    made = []
    worker_cache("k", lambda: made.append(1) or "v")
    assert worker_cache("k", lambda: "other") == "v"
    run_jobs(abs, [1])
    assert worker_cache("k", lambda: "fresh") == "fresh"


def test_options_are_checked():
    assert RunOptions(backend="ray").backend is Backend.RAY
    with pytest.raises(ExperimentError, match="at least 1"):
        RunOptions(workers=0)
    with pytest.raises(ExperimentError, match="needs the ray backend"):
        RunOptions(address="auto")
    with pytest.raises(ValueError, match="'spark' is not a valid Backend"):
        RunOptions(backend="spark")


def test_ray_backend_without_ray_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if Ray were not installed
    with pytest.raises(ExperimentError, match=r"pip install '\.\[ray\]' \(or make setup-ray\)"):
        run_jobs(abs, [1, 2], RunOptions(backend="ray"))
