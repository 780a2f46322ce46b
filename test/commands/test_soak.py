"""``pioneer-push soak`` end to end, shortened: the chain under load, counted and measured."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from pioneer_push_predictor.config import shipped_model_path


@pytest.mark.slow
def test_a_short_soak_reports_every_measure(tmp_path):
    """The chain's four processes start, run 20 s of calls and stop (~60 s on 2 busy cores:
    the one test of the soak end to end; the 10-minute run is ``pioneer-push soak``).

    No CPU hog here (its bound is tested in test/soak, the driver's real time under a hog
    on every core in test/ros/test_driver_real_time.py): on a machine that other jobs keep
    busy, the hog on top starved the driver for over a second. How many calls fit into 20 s
    depends on the machine's load (one prediction took 3-13 s with other jobs on both
    cores), so the counts asked for are small; every other target stays: no failed call, no
    node lost, memory, drift. Two warm-up cycles, not one: after one, the predictor node's
    first measurement sometimes came before its first answers had allocated their caches
    (start 193–249 MB over six runs, the end 242–284 MB), and its "growth" was up to 59 MB
    with this model and with the one before; after two, 26–30 MB."""
    if not shipped_model_path().is_file():
        pytest.skip("no shipped model")
    out = tmp_path / "soak"
    done = subprocess.run(
        [sys.executable, "-m", "pioneer_push_predictor.cli", "soak", "--duration", "20",
         "--clients", "2", "--hog-workers", "0", "--push-duration", "1", "--warm-up", "2",
         "--min-calls", "3", "--min-resets", "1", "--min-pushes", "1", "--out", str(out)],
        capture_output=True, text=True, timeout=400,
    )  # fmt: skip
    assert (out / "soak.json").is_file(), (
        f"soak exited {done.returncode} without a report:\n{done.stdout[-3000:]}\n"
        f"{done.stderr[-3000:]}"
    )
    report = json.loads((out / "soak.json").read_text())
    assert done.returncode == (0 if not report["misses"] else 1), done.stdout + done.stderr
    assert report["misses"] == [], _what_went_wrong(report, out / "nodes.log")
    assert report["targets"]["min_predict_calls"] == 3
    assert report["predict_push"]["failed"] == 0
    assert report["predict_push"]["total"] >= 3 and report["pushes"]["ok"] >= 1
    assert all(report["nodes_alive_at_end"].values())
    assert "Traceback" not in (out / "nodes.log").read_text()
    assert report["predict_push"]["latency_s"]["p99"] > 0.0
    assert set(report["rss_mb"]) == {"fake_pioneer_driver", "pointcloud_node", "predictor_node",
                                     "push_executor"}  # fmt: skip
    assert abs(report["drift"]) < 0.01
    assert (out / "soak.md").read_text().startswith("# Soak")
    assert (out / "nodes.log").stat().st_size > 0


def _what_went_wrong(report: dict, log: Path) -> str:
    """The misses, every failed call's reason and the nodes' warnings and errors: a soak
    that fails once in a loaded CI run must say why without a rerun."""
    failures = [f for key in ("predict_push", "resets", "pushes") for f in report[key]["failures"]]
    lines = log.read_text(errors="replace").splitlines() if log.is_file() else []
    noisy = [line for line in lines if "[WARN]" in line or "[ERROR]" in line]
    return "\n".join([f"misses: {report['misses']}", "failures:", *failures,
                      "warnings and errors of the nodes (last 40):", *noisy[-40:]])  # fmt: skip
