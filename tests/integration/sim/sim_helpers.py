"""Helpers shared by the MuJoCo simulation tests."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
BAR_LITE = ROOT / "configs" / "bar_lite.yaml"
BAR = [sys.executable, "-m", "bar.cli.main"]


def run_bar(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    """The real command line, as a user runs it."""
    return subprocess.run([*BAR, *args], capture_output=True, text=True, timeout=timeout,
                          cwd=ROOT)


def variant(tmp_path: Path, old: str, new: str, name: str = "robot.yaml") -> Path:
    """bar_lite with one text edit, written where its relative paths still resolve."""
    text = BAR_LITE.read_text()
    assert old in text, old
    text = text.replace(old, new)
    text = text.replace("model: models/bar_lite.xml", f"model: {ROOT}/configs/models/bar_lite.xml")
    text = text.replace("policy: policies/", f"policy: {ROOT}/configs/policies/")
    text = text.replace("hardware:", f"mode_manager:\n  statechart: {ROOT}/statecharts/"
                        "mode_manager.yaml\n\nhardware:", 1)
    path = tmp_path / name
    path.write_text(text)
    return path
