"""The Ray backend gives the same results as the processes backend (a local Ray, 2 CPUs).

Skipped when Ray is not installed (``make setup-ray``; ``make test`` installs it)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

ray = pytest.importorskip("ray", reason="the Ray backend is optional: make setup-ray")

from pioneer_push_predictor.cli import main  # noqa: E402
from pioneer_push_predictor.experiments import (  # noqa: E402
    PushDataset,
    RolloutJob,
    RunOptions,
    run_jobs,
    simulate,
)
from pioneer_push_predictor.sim.errors import SimError  # noqa: E402

pytestmark = pytest.mark.ray


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    """One local Ray instance with 2 CPUs for this module (run_jobs joins it)."""
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False,
             configure_logging=False)  # fmt: skip
    yield
    ray.shutdown()


def test_collect_is_the_same_on_both_backends(tmp_path):
    base = ["collect", "--object", "l_prism", "--link", "front", "--contacts", "2",
            "--rollouts", "2", "--yaw-rates", "0", "10", "--duration", "2", "--seed", "5",
            "--workers", "2"]  # fmt: skip
    assert main([*base, "--out", str(tmp_path / "p.npz")]) == 0
    assert main([*base, "--backend", "ray", "--out", str(tmp_path / "r.npz")]) == 0
    one = PushDataset.load(tmp_path / "p.npz").to_arrays()
    two = PushDataset.load(tmp_path / "r.npz").to_arrays()
    assert list(one) == list(two) and len(PushDataset.load(tmp_path / "r.npz")) == 8
    for key in one:
        np.testing.assert_array_equal(one[key], two[key], err_msg=key)


def test_evaluate_is_the_same_on_both_backends(tiny_model, tmp_path):
    base = ["evaluate", "--model", str(tiny_model), "--objects", "cuboid", "--predictors",
            "baseline,ro,ro3oe,oracle", "--query-poses", "2", "--repeats", "2", "--links",
            "front", "--workers", "2"]  # fmt: skip
    assert main([*base, "--out", str(tmp_path / "p")]) == 0
    assert main([*base, "--backend", "ray", "--out", str(tmp_path / "r")]) == 0

    def rows(name):
        summary = json.loads((tmp_path / name / "summary.json").read_text())
        return [{k: v for k, v in r.items() if "seconds" not in k} for r in summary["rows"]]

    one, two = rows("p"), rows("r")
    assert len(one) == 8 and one == two  # 4 predictors × (cuboid, total), every number equal


def test_a_failing_job_raises_its_own_error():
    bad = RolloutJob("type: blob\nmass: 1\n", "blob", (0.15, 0.35), np.zeros(7), np.zeros(7),
                     (0.1, 0.0), 1.0, 0)  # fmt: skip
    with pytest.raises(SimError, match="'type' must be one of") as info:
        run_jobs(simulate, [bad], RunOptions(workers=2, backend="ray"))
    assert not isinstance(info.value, ray.exceptions.RayTaskError)
