"""``bar run`` on simulated MIT-mode motors: the operator's session, faults, Ctrl-C."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from in_process import bar_main
from loopback import on_free_port

from bar.cli.main import main
from bar.hardware.mit import MitCanHardware
from bar.msgs import DiagnosticArray
from bar.runtime import ControlLoop, WallClock, build_stack
from bar.runtime.pacer import Pacer
from bar.runtime.wall import WallClockRun
from bar.topics import DIAGNOSTICS
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "bar_lite_can.yaml"
BAR = [sys.executable, "-m", "bar.cli.main"]
LOADED_MACHINE = (("reply_timeout_ms: 30 ", "reply_timeout_ms: 1000 "),
                  ("can_timeout_ms: 200 ", "can_timeout_ms: 5000 "))
"""What a busy test machine needs of the simulated motors' deadlines.

The simulated firmware answers from a thread of the test's own process (issue 13 moves it
to a process of its own); on a loaded 2-core machine that thread, or the loop's start, can be
held up for longer than the shipped 30 ms reply timeout, 50 ms stale-state limit and 200 ms
firmware watchdog (seen: 680 ms between entering motor mode and the first tick), which is
the test machine failing, not the driver. These tests check the session's sequence and
reports, not real-time deadlines, so their copy of the robot takes the longest deadlines the
validator allows: 1 s for a reply and for a stale joint state, 5 s for the firmware watchdog.
The deadlines themselves are tested in tests/unit/hardware/mit and tests/unit/safety.
"""
LOADED_MACHINE_SAFETY = "\nsafety:\n  state_timeout_ms: 1000\n"
SESSION = "0.3:damp,0.6:start_locomotion,0.8:load,5.0:start_locomotion,5.6:damp,6.0:quit"


def can_robot(tmp_path: Path) -> Path:
    """bar_lite_can on a free Zenoh port, with the loaded-machine deadlines."""
    path = on_free_port(CONFIG, tmp_path)
    text = path.read_text()
    for old, new in LOADED_MACHINE:
        assert old in text, old
        text = text.replace(old, new)
    assert "\nsafety:" not in text
    path.write_text(text + LOADED_MACHINE_SAFETY)
    return path


def bar_run(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*BAR, "run", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=timeout, env=os.environ | {"PYTHONPATH": str(ROOT)})


def test_the_operators_session_on_simulated_motors(tmp_path: Path) -> None:
    r = bar_run(str(can_robot(tmp_path)), "--script", SESSION, "--duration", "15")
    out = r.stdout
    assert r.returncode == 4, out + r.stderr  # the early start_locomotion was refused
    assert "on mit_can (4 buses, 23 motors, simulated motors on virtual buses) at 500 Hz" in out
    assert re.search(r"start in zero_torque: joint_state_broadcaster, zero_torque_controller",
                     out)
    steps = [
        r"zero_torque → damping  \(damp, trigger\)",
        r"start_locomotion refused: .*damping",
        r"damping → standby  \(load, trigger\)",
        r"standby finished; max pose error 0\.0\d+ rad",
        r"standby → locomotion  \(start_locomotion, trigger\)",
        r"locomotion → damping  \(damp, trigger\)",
        r"damping → finished  \(quit, trigger\)",
        r"exit motor mode sent to 23 motors; 23 confirmed",
        r"simulated motors still in motor mode: 0",
        r"ended: quit at [\d.]+ s in finished",
        r"loop: \d+ ticks in [\d.]+ s = [\d.]+ Hz \(target 500 Hz\)",
        r"period jitter: p50 \d+ µs, p99 \d+ µs, max \d+ µs",
        r"overruns: \d+",
        r"CAN: frames sent \d+, frames received \d+, .*unknown id 0, bad length 0",
        r"session: not as asked: 1 intent refused: start_locomotion at",
    ]
    at = 0
    for step in steps:
        m = re.compile(step).search(out, at)
        assert m, f"{step!r} not found (in order) in:\n{out}"
        at = m.end()
    assert "safety fault" not in out
    assert "real-time scheduling: " in out and "CPU affinity: " in out


@pytest.mark.parametrize(("sig", "code", "reason"), [
    (signal.SIGINT, 130, "ended: interrupted"),
    (signal.SIGTERM, 143, "ended: terminated (143)"),
])
def test_ctrl_c_or_sigterm_exits_motor_mode_and_reports(sig: int, code: int, reason: str,
                                                       tmp_path: Path) -> None:
    proc = subprocess.Popen([*BAR, "run", str(can_robot(tmp_path)), "--no-realtime"],
                            cwd=ROOT, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            env=os.environ | {"PYTHONPATH": str(ROOT)})
    assert proc.stdout is not None
    lines = []
    for line in proc.stdout:
        lines.append(line)
        if "start in zero_torque" in line:
            break
    time.sleep(0.5)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=30)
    out = "".join(lines) + out
    assert proc.returncode == code, out + err
    assert "exit motor mode sent to 23 motors; 23 confirmed" in out
    assert "simulated motors still in motor mode: 0" in out
    assert reason in out and "period jitter" in out
    assert "Traceback" not in err


def test_bar_run_refuses_a_simulation_and_bad_input_plainly(tmp_path: Path) -> None:
    def bar_run(*args: str) -> subprocess.CompletedProcess[str]:  # refused before any start
        return bar_main("run", *args)

    r = bar_run(str(ROOT / "configs" / "bar_lite.yaml"), "--duration", "1")
    assert r.returncode == 1
    assert "bar run: error: bar run drives hardware on the wall clock" in r.stderr
    assert "Traceback" not in r.stderr
    r = bar_run(str(CONFIG), "--script", "1.0:jump")
    assert r.returncode == 1 and "unknown action 'jump'" in r.stderr
    broken = tmp_path / "broken.yaml"
    text = CONFIG.read_text().replace("model: DM8009,   direction:  1, zero_offset:  0.3092",
                                      "model: DM8090,   direction:  1, zero_offset:  0.3092")
    broken.write_text(text.replace("../statecharts", str(ROOT / "statecharts")))
    (tmp_path / "statecharts").symlink_to(ROOT / "statecharts")
    r = bar_run(str(broken))
    assert r.returncode == 1
    assert "unknown motor model 'DM8090'; did you mean 'DM8009'?" in r.stderr
    assert "Traceback" not in r.stderr


def _stack_on_can(tmp_path: Path):  # type: ignore[no-untyped-def]
    report = validate_path(can_robot(tmp_path))
    assert report.loaded is not None and report.chart is not None
    stack = build_stack(report.loaded, clock=WallClock(), chart=report.chart)
    assert isinstance(stack.hardware, MitCanHardware)
    return stack


def test_a_motor_going_silent_mid_run_drops_the_robot_to_damping(tmp_path: Path) -> None:
    stack = _stack_on_can(tmp_path)
    hw = stack.hardware
    assert isinstance(hw, MitCanHardware) and hw.sim is not None
    loop = ControlLoop(stack)
    mm = stack.mode_manager
    seen: list[str] = []
    silenced: list[float] = []

    def operator(t: float) -> None:
        if mm.state == "zero_torque" and not seen:
            seen.append(mm.trigger("damp").message)
        elif mm.state == "damping" and len(seen) == 1:
            seen.append(mm.trigger("load").message)
        elif mm.state == "standby" and not silenced and t > 1.0:
            hw.sim.motor("left_knee").silent = True  # type: ignore[union-attr]
            silenced.append(t)
        elif silenced and mm.state == "damping":
            mm.trigger("quit")

    try:
        WallClockRun(loop, Pacer(loop.period), duration=8.0, after_tick=operator).run()
    finally:
        loop.stop()
    assert seen == ["damp: zero_torque → damping", "load: damping → standby"]
    assert silenced, "standby was never reached"
    fault = [r for r in mm.transitions if r.event == "safety_fault"]
    assert fault and fault[0].source == "standby" and fault[0].target == "damping"
    assert "left_knee" in fault[0].cause
    assert mm.state == "finished"
    assert hw.state.motor_fault_message[3].startswith("no reply for")
    # A silent motor cannot be told to leave motor mode (its own CAN watchdog makes it go
    # limp once it has heard nothing for can_timeout_ms); every other one was, and the
    # report says which did not answer.
    assert set(hw.sim.enabled()) <= {"left_knee"}
    assert "22 confirmed; no answer from left_knee" in hw.exit_report


def test_diagnostics_are_published_once_a_second(tmp_path: Path) -> None:
    stack = _stack_on_can(tmp_path)
    sub = stack.bus.subscribe(DIAGNOSTICS.name)
    loop = ControlLoop(stack)
    try:
        result = WallClockRun(loop, Pacer(loop.period), duration=1.3).run()
    finally:
        loop.stop()
    assert result.reason == "duration"
    (msg,) = sub.take()
    assert isinstance(msg, DiagnosticArray)
    names = [s.name for s in msg.status]
    assert names == ["loop", "hardware"]
    loop_status, hw_status = msg.status
    assert loop_status.values["rate_hz"] > 0 and "jitter_p99_us" in loop_status.values
    assert hw_status.values["frames_received"] > 0 and hw_status.message == "ok"


def test_bar_run_main_in_process_keyboard_needs_a_terminal(capsys: pytest.CaptureFixture[str],
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    read, write = os.pipe()
    monkeypatch.setattr(sys, "stdin", os.fdopen(read))
    try:
        code = main(["run", str(CONFIG), "--keyboard", "--duration", "0.2", "--no-realtime"])
    finally:
        os.close(write)
    err = capsys.readouterr().err
    assert code == 1
    assert "--keyboard needs a terminal on stdin" in err
