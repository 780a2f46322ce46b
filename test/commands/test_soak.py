"""``pioneer-push soak`` end to end, shortened: the chain under load, counted and measured."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

pytest.importorskip("rclpy")

from pioneer_push_predictor.push_service import shipped_model_path


@pytest.mark.slow
def test_a_short_soak_reports_every_measure(tmp_path):
    if not shipped_model_path().is_file():
        pytest.skip("no shipped model")
    out = tmp_path / "soak"
    done = subprocess.run(
        [sys.executable, "-m", "pioneer_push_predictor.cli", "soak", "--duration", "20",
         "--clients", "2", "--hog-workers", "1", "--push-duration", "1", "--out", str(out)],
        capture_output=True, text=True, timeout=400,
    )  # fmt: skip
    report = json.loads((out / "soak.json").read_text())
    assert done.returncode == (0 if not report["misses"] else 1), done.stdout + done.stderr
    assert report["misses"] == [], report["misses"]
    assert report["predict_push"]["failed"] == 0
    assert report["predict_push"]["total"] >= 10 and report["pushes"]["ok"] >= 1
    assert report["predict_push"]["latency_s"]["p99"] > 0.0
    assert set(report["rss_mb"]) == {"fake_pioneer_driver", "pointcloud_node", "predictor_node",
                                     "push_executor"}  # fmt: skip
    assert abs(report["drift"]) < 0.01
    assert (out / "soak.md").read_text().startswith("# Soak")
    assert (out / "nodes.log").stat().st_size > 0
