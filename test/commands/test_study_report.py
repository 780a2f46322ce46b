"""scripts/study.py: a rerun rewrites only the generated part of RESULTS.md."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _study():
    spec = importlib.util.spec_from_file_location("study_script", ROOT / "scripts/study.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_rerun_keeps_the_hand_written_prose(tmp_path, monkeypatch):
    study = _study()
    path = tmp_path / "RESULTS.md"
    monkeypatch.setattr(
        study, "generated_section", lambda s: f"{study.BEGIN}\nrun {s}\n{study.END}\n"
    )
    study.write_results_md(1, path)
    text = path.read_text()
    assert "run 1" in text and "hand-written" in text
    path.write_text(text.replace("part alone.)", "part alone.)\n\nMy prose."))
    study.write_results_md(2, path)
    text = path.read_text()
    assert "run 2" in text and "run 1" not in text and "My prose." in text
