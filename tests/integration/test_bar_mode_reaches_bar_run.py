"""`bar mode INTENT` reaches a running `bar run` over Zenoh on loopback."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from loopback import on_free_port

ROOT = Path(__file__).resolve().parents[2]
BAR = [sys.executable, "-m", "bar.cli.main"]
WAIT_S = 60.0
"""A bound on waiting for a process (never an assertion about speed)."""


def test_a_trigger_from_another_process_switches_the_running_robot(tmp_path: Path) -> None:
    # The robot on a port of its own (another run may hold the default 7448); the session
    # is long and is ended by the operator's `bar mode quit`, so a slow machine cannot end
    # it (by --duration) before the trigger arrives.
    robot = on_free_port(ROOT / "configs" / "bar_lite_can.yaml", tmp_path)
    run = subprocess.Popen(
        [*BAR, "run", str(robot), "--duration", "300", "--no-realtime"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )

    def bar_mode(intent: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([*BAR, "mode", intent, "--config", str(robot), "--timeout", "30"],
                              cwd=ROOT, capture_output=True, text=True, timeout=WAIT_S)

    try:
        assert run.stdout is not None
        deadline = time.monotonic() + WAIT_S
        seen = []
        while not any("start in zero_torque" in line for line in seen):
            assert time.monotonic() < deadline and run.poll() is None, "".join(seen)
            seen.append(run.stdout.readline())
        assert any("transport: Zenoh" in line for line in seen), "".join(seen)
        mode = bar_mode("damp")
        assert mode.returncode == 0, mode.stdout + mode.stderr
        assert "damp: zero_torque → damping" in mode.stdout
        done = bar_mode("quit")
        assert done.returncode == 0, done.stdout + done.stderr
        rest, _ = run.communicate(timeout=WAIT_S)
    finally:
        if run.poll() is None:
            run.kill()
    assert "zero_torque → damping  (damp, trigger)" in rest
    assert "damping → finished  (quit, trigger)" in rest
    assert run.returncode == 0
