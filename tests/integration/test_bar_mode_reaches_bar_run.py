"""`bar mode INTENT` reaches a running `bar run` over Zenoh on loopback."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BAR = [sys.executable, "-m", "bar.cli.main"]


def test_a_trigger_from_another_process_switches_the_running_robot() -> None:
    run = subprocess.Popen(
        [*BAR, "run", "configs/bar_lite_can.yaml", "--duration", "10", "--no-realtime"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
    )
    try:
        assert run.stdout is not None
        deadline = time.monotonic() + 60
        seen = []
        while not any("start in zero_torque" in line for line in seen):
            assert time.monotonic() < deadline and run.poll() is None, "".join(seen)
            seen.append(run.stdout.readline())
        assert any("transport: Zenoh" in line for line in seen), "".join(seen)
        mode = subprocess.run([*BAR, "mode", "damp"], cwd=ROOT, capture_output=True,
                              text=True, timeout=60)
        assert mode.returncode == 0, mode.stdout + mode.stderr
        assert "damp: zero_torque → damping" in mode.stdout
        rest, _ = run.communicate(timeout=60)
    finally:
        if run.poll() is None:
            run.kill()
    assert "zero_torque → damping  (damp, trigger)" in rest
    assert run.returncode == 0
