"""Helpers for the policy integration tests: bar_lite on a free loopback port, runner processes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from loopback import free_port  # noqa: F401  (the policy tests import it from here)

ROOT = Path(__file__).resolve().parents[2]
BAR_LITE = ROOT / "configs" / "bar_lite.yaml"
BAR = [sys.executable, "-m", "bar.cli.main"]
WAIT_S = 30.0
"""A bound on waiting for a process (never an assertion about speed)."""


def robot_file(tmp_path: Path, port: int, edits: tuple[tuple[str, str], ...] = (),
               name: str = "robot.yaml") -> Path:
    """bar_lite listening on ``port``, its relative paths made absolute, with text edits."""
    text = BAR_LITE.read_text()
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new)
    text = text.replace("model: models/bar_lite.xml", f"model: {ROOT}/configs/models/bar_lite.xml")
    text = text.replace("policy: policies/", f"policy: {ROOT}/configs/policies/")
    text = text.replace("tcp/127.0.0.1:7448", f"tcp/127.0.0.1:{port}")
    text = text.replace("hardware:", f"mode_manager:\n  statechart: {ROOT}/statecharts/"
                        "mode_manager.yaml\n\nhardware:", 1)
    path = tmp_path / name
    path.write_text(text)
    return path


def start_runner(config: Path, *extra: str) -> subprocess.Popen[str]:
    """``bar policy run CONFIG`` as a second process."""
    return subprocess.Popen([*BAR, "policy", "run", str(config), *extra], cwd=ROOT, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            stdin=subprocess.DEVNULL)
