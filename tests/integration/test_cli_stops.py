"""Signals at any moment of a command: the status says which, nothing is lost or left behind.

Real processes, real signals; every wait is on an event (a line printed, a process up).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from stop_helpers import (
    CAN,
    ENV,
    ROOT,
    bar_lite_on_own_port,
    gone,
    kill_if_alive,
    read_until,
    runner_of,
    spawn,
    wait_for,
)

from bar.record import read_recording


def _no_traceback(err: str) -> None:
    assert "Traceback" not in err, err


def test_sigterm_right_after_spawn_ends_with_143_and_no_traceback() -> None:
    proc = spawn("validate")
    proc.send_signal(signal.SIGTERM)
    _out, err = proc.communicate(timeout=60)
    # -15: it came before Python ran any of bar (the shell shows that as 143 too)
    assert proc.returncode in (143, -signal.SIGTERM), err
    _no_traceback(err)


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_the_heavy_imports_gives_its_status_and_no_traceback(
        sig: int, code: int) -> None:
    # -X importtime prints each import as it completes: numpy is imported by bar's own
    # modules, after the handlers, in the middle of the imports
    proc = subprocess.Popen([sys.executable, "-X", "importtime", "-m", "bar.cli.main",
                             "validate"], cwd=ROOT, env=ENV, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stderr is not None
    for line in proc.stderr:
        if line.rstrip().endswith(" numpy"):
            break
    proc.send_signal(sig)
    _out, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err[-2000:]
    _no_traceback(err)


def _readable(path: Path) -> dict[str, list[object]]:
    data = read_recording(path)
    assert data, f"{path} has no messages"
    return data  # type: ignore[return-value]


@pytest.mark.parametrize(("moment", "sig", "code"), [
    ("while waiting for the runner", signal.SIGINT, 130),
    ("mid-run", signal.SIGTERM, 143),
    ("while writing the outputs", signal.SIGTERM, 143),
])
def test_a_signal_at_any_moment_of_bar_sim_record_leaves_a_readable_mcap_and_no_runner(
        tmp_path: Path, moment: str, sig: int, code: int) -> None:
    config = bar_lite_on_own_port(tmp_path)
    record, summary = tmp_path / "run.mcap", tmp_path / "summary.json"
    # The plot keeps bar sim writing outputs for a while after the loop's report (matplotlib),
    # so a signal sent right after "transitions:" arrives while it still writes them. That
    # moment needs no particular session, only an ended one: a short script that ends in
    # quit, with the runner process started all the same, instead of the default 21 s.
    plot = ["--plot", str(tmp_path / "run.png"), "--script", "0.3:damp,1.0:quit",
            "--runner", "process"] if moment == "while writing the outputs" else []
    proc = spawn("sim", str(config), "--record", str(record), "--summary", str(summary), *plot)
    assert proc.stdout is not None and proc.stderr is not None
    runner = None
    try:
        runner = wait_for("the policy runner process", lambda: runner_of(proc.pid))
        if moment == "mid-run":
            read_until(proc.stderr, " remote")  # the progress bar, in START_REMOTE
        elif moment == "while writing the outputs":
            read_until(proc.stdout, "transitions:")  # the loop has ended
        # Stopped while the signal is sent, so it lands at the moment read above, however
        # slowly this test was scheduled after reading it.
        os.kill(proc.pid, signal.SIGSTOP)
        proc.send_signal(sig)
        os.kill(proc.pid, signal.SIGCONT)
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == code, out + err
        _no_traceback(err)
        assert isinstance(runner, int)
        wait_for("the runner to end with bar sim", lambda: gone(runner), timeout=30)
        data = _readable(record)
        if moment != "while waiting for the runner":  # else perhaps not a tick has run yet
            assert "/control_mode" in data and "/lite/joint_states" in data
        assert json.loads(summary.read_text())["final_state"]
        if moment != "while writing the outputs":
            assert "the run ended early" in out
    finally:
        kill_if_alive(proc.pid)
        kill_if_alive(runner if isinstance(runner, int) else None)


def test_the_runner_ends_even_when_bar_sim_is_killed_outright(tmp_path: Path) -> None:
    config = bar_lite_on_own_port(tmp_path)
    proc = spawn("sim", str(config), "--quiet")
    runner = None
    try:
        runner = wait_for("the policy runner process", lambda: runner_of(proc.pid))
        proc.kill()  # SIGKILL: no handler, no finally — only the runner's own watch
        proc.wait(timeout=30)
        assert isinstance(runner, int)
        wait_for("the orphaned runner to end", lambda: gone(runner), timeout=30)
    finally:
        kill_if_alive(proc.pid)
        kill_if_alive(runner if isinstance(runner, int) else None)


def test_a_second_signal_during_shutdown_waits_until_the_motors_left_motor_mode() -> None:
    proc = spawn("run", str(CAN), "--no-realtime", "--no-transport")
    assert proc.stdout is not None
    try:
        seen = read_until(proc.stdout, "start in zero_torque")
        # Both signals pending at once: SIGINT is handled first and starts the shutdown,
        # SIGTERM lands in it.
        os.kill(proc.pid, signal.SIGSTOP)
        os.kill(proc.pid, signal.SIGINT)
        os.kill(proc.pid, signal.SIGTERM)
        os.kill(proc.pid, signal.SIGCONT)
        out, err = proc.communicate(timeout=60)
    finally:
        kill_if_alive(proc.pid)
    out = seen + out
    assert proc.returncode == 130, out + err
    assert "SIGTERM: already stopping; deferred until the motors have left motor mode" in err
    assert "exit motor mode sent to 23 motors; 23 confirmed" in out
    assert "simulated motors still in motor mode: 0" in out
    assert "ended:" not in out  # acted on once the motors were out: the report is cut
    _no_traceback(err)
