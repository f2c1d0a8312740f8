"""Helpers shared by the MuJoCo simulation tests."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from loopback import on_free_port

ROOT = Path(__file__).resolve().parents[3]
BAR_LITE = ROOT / "configs" / "bar_lite.yaml"
BAR = [sys.executable, "-m", "bar.cli.main"]


def run_bar(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    """The real command line, as a user runs it."""
    return subprocess.run([*BAR, *args], capture_output=True, text=True, timeout=timeout,
                          cwd=ROOT)


def bar_lite(tmp_path: Path, name: str = "robot.yaml") -> Path:
    """bar_lite listening on a free port (another run may hold the default 7448)."""
    return on_free_port(BAR_LITE, tmp_path, name=name)


def variant(tmp_path: Path, old: str, new: str, name: str = "robot.yaml") -> Path:
    """bar_lite on a free port with one text edit, where its relative paths still resolve."""
    path = bar_lite(tmp_path, name)
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new))
    return path
