"""Helpers for the signal tests: real processes, real signals, waits on events."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

from loopback import free_port

ROOT = Path(__file__).resolve().parents[1].parent
BAR = [sys.executable, "-m", "bar.cli.main"]
BAR_LITE = ROOT / "configs" / "bar_lite.yaml"
CAN = ROOT / "configs" / "bar_lite_can.yaml"
ENV = os.environ | {"PYTHONPATH": str(ROOT)}


def bar_lite_on_own_port(tmp_path: Path) -> Path:
    """bar_lite listening on a port of its own (other test runs may hold 7448)."""
    text = BAR_LITE.read_text()
    old = "listen: [tcp/127.0.0.1:7448]"
    assert old in text
    text = text.replace(old, f"listen: [tcp/127.0.0.1:{free_port()}]")
    text = text.replace("model: models/", f"model: {ROOT}/configs/models/")
    text = text.replace("policy: policies/", f"policy: {ROOT}/configs/policies/")
    text = text.replace("hardware:", f"mode_manager:\n  statechart: {ROOT}/statecharts/"
                        "mode_manager.yaml\n\nhardware:", 1)
    path = tmp_path / "robot.yaml"
    path.write_text(text)
    return path


def spawn(*args: str, **kw: object) -> subprocess.Popen[str]:
    """``bar ARGS`` as a user starts it."""
    options: dict[str, object] = {"cwd": ROOT, "env": ENV, "text": True,
                                  "stdout": subprocess.PIPE, "stderr": subprocess.PIPE}
    options.update(kw)
    return subprocess.Popen([*BAR, *args], **options)  # type: ignore[call-overload,no-any-return]


def wait_for(what: str, check: Callable[[], object], timeout: float = 90.0) -> object:
    """Poll ``check`` until it answers something true; fail naming ``what``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        found = check()
        if found:
            return found
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


def read_until(stream: object, needle: str) -> str:
    """Read lines from ``stream`` until one contains ``needle``; all read so far."""
    seen = []
    for line in stream:  # type: ignore[attr-defined]
        seen.append(line)
        if needle in line:
            return "".join(seen)
    raise AssertionError(f"{needle!r} never came; got:\n{''.join(seen)}")


def children(pid: int) -> list[int]:
    """Live (not zombie) processes whose parent is ``pid``."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            found.append(int(entry.name))
    return found


def runner_of(pid: int) -> int | None:
    """The ``bar policy run`` child of ``pid``, if it has one."""
    for child in children(pid):
        try:
            if b"policy\x00run" in Path(f"/proc/{child}/cmdline").read_bytes():
                return child
        except OSError:
            continue
    return None


def gone(pid: int) -> bool:
    """True once ``pid`` has exited (a zombie waiting for a reaper counts as gone)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return True
    return state == "Z"


def kill_if_alive(pid: int | None) -> None:
    """Clean up after a failed test (never leaves a process behind)."""
    if pid is not None and not gone(pid):
        os.kill(pid, signal.SIGKILL)
