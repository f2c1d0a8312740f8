"""``bar run`` on 23 simulated motors whose firmware runs in other processes.

The documented session reaches locomotion without a fault; a firmware process killed
mid-run drops the robot to damping on the first tick past the reply timeout, naming the
motors; a refused intent or an unfinished script exits non-zero; a silent motor refuses
the start and is named; no firmware process outlives its driver.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np

from bar.hardware.mit import MitCanHardware
from bar.hardware.mit.sim_process import FirmwareProcesses
from bar.runtime import ControlLoop, WallClock, build_stack
from bar.runtime.pacer import Pacer
from bar.runtime.run_summary import EXIT_NOT_AS_ASKED
from bar.runtime.wall import WallClockRun
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "bar_lite_can.yaml"
DOCUMENTED = "0.5:damp,1.2:load,5.5:start_locomotion,6.5:damp,7.0:quit"  # docs/cli.md


def bar_run(*args: str, timeout: float = 90.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "bar.cli.main", "run", *args,
                           "--no-transport"], capture_output=True, text=True, cwd=ROOT,
                          timeout=timeout, env=os.environ | {"PYTHONPATH": str(ROOT)})


def gone(pid: int) -> bool:
    """No such process, or only a zombie waiting to be reaped."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return True
    return state in ("Z", "X")


def wait_until_gone(pids: list[int], seconds: float = 20.0) -> list[int]:
    end = time.monotonic() + seconds
    while time.monotonic() < end and not all(gone(p) for p in pids):
        time.sleep(0.05)
    return [p for p in pids if not gone(p)]


def host_stalled(summary_file: Path) -> bool:
    """Whether the loop itself stood still longer than the motors' reply timeout.

    A shared machine (or a virtual one) can stop every process for ~100 ms; the motors
    then rightly look silent. Only such a run, proven stalled by the loop's own jitter
    figure, is run again; a fault without a stall fails at once.
    """
    if not summary_file.exists():
        return False
    s = json.loads(summary_file.read_text())
    return bool(s["safety_events"]) and s["jitter_us"]["max"] >= 30_000


def firmware_starved(summary_file: Path) -> bool:
    """Whether the simulated firmware, not the driver, fell behind on a loaded machine.

    Its four processes share one CPU with whatever else runs there (other sessions' real
    time processes too); when that CPU is saturated many replies come after the tick's
    window and some motor stays silent past the reply timeout. Such a run (every fault a
    silence, a tenth of the replies late) is run again once; any other fault fails at once.
    """
    if not summary_file.exists():
        return False
    s = json.loads(summary_file.read_text())
    faults = [e["message"] for e in s["motor_fault_events"] if e["message"]]
    late = sum(c["late"] for c in s["buses"].values())
    sent = sum(c["sent"] for c in s["buses"].values())
    return bool(faults) and all(m.startswith("no reply") for m in faults) and late > 0.1 * sent


def test_the_documented_session_reaches_locomotion_without_a_fault(tmp_path: Path) -> None:
    # The shipped file, its 30 ms reply timeout included: the simulated firmware answers
    # well inside it on this machine now, loaded too (docs/performance.md).
    summary_file = tmp_path / "run.json"
    r = bar_run(str(CONFIG), "--script", DOCUMENTED, "--summary", str(summary_file))
    if r.returncode != 0 and (host_stalled(summary_file) or firmware_starved(summary_file)):
        r = bar_run(str(CONFIG), "--script", DOCUMENTED, "--summary", str(summary_file))
    out = r.stdout
    assert r.returncode == 0, out + r.stderr
    assert "safety fault" not in out and "motor fault" not in out
    assert "firmware: 4 firmware processes on CPU" in out
    assert "session: as asked: 5 script actions performed, final state finished" in out
    s = json.loads(summary_file.read_text())
    assert [(t["source"], t["target"]) for t in s["transitions"]] == [
        ("zero_torque", "damping"), ("damping", "standby"), ("standby", "locomotion"),
        ("locomotion", "damping"), ("damping", "finished")]
    assert s["final_state"] == "finished" and s["exit_code"] == 0
    assert s["safety_events"] == [] and s["motor_faults"] == 0 and s["refused"] == []
    assert s["script_complete"] is True
    for key in ("ticks", "achieved_rate_hz", "overruns", "jitter_us", "tick_work_us"):
        assert key in s
    assert set(s["jitter_us"]) == set(s["tick_work_us"]) == {"p50", "p99", "max"}
    assert sorted(s["buses"]) == ["can0", "can1", "can2", "can3"]
    for c in s["buses"].values():
        assert set(c) >= {"sent", "received", "late", "missed", "unknown_id", "bad_length"}
        assert c["sent"] > 0 and c["received"] > 0 and c["unknown_id"] == c["bad_length"] == 0
    assert set(s["host_tuning"]) == {"scheduling", "affinity", "memory", "gc",
                                     "simulated_firmware"}
    assert s["exit_report"] == "exit motor mode sent to 23 motors; 23 confirmed"
    # The firmware ran in other processes, and none of them outlived the run.
    pids = list(s["firmware_pids"].values())
    assert len(pids) == 5 and os.getpid() not in pids
    assert wait_until_gone(pids) == []


def test_a_refused_intent_ends_the_session_non_zero_with_a_closing_line() -> None:
    r = bar_run(str(CONFIG), "--script", "0.2:start_locomotion,0.5:quit")
    assert r.returncode == EXIT_NOT_AS_ASKED, r.stdout + r.stderr
    last = r.stdout.strip().splitlines()[-1]
    assert last.startswith("session: not as asked: 1 intent refused: start_locomotion at ")
    assert "Traceback" not in r.stderr


def test_a_script_that_did_not_reach_its_end_exits_non_zero() -> None:
    r = bar_run(str(CONFIG), "--duration", "0.5", "--script", "0.1:damp,30.0:quit")
    assert r.returncode == EXIT_NOT_AS_ASKED, r.stdout + r.stderr
    assert ("session: not as asked: the script did not reach its end (1 actions performed "
            "before the run ended: duration)") in r.stdout


def test_a_silent_motor_refuses_the_start_naming_it(tmp_path: Path) -> None:
    text = CONFIG.read_text().replace(
        "    can_timeout_ms: 200", "    can_timeout_ms: 200\n    silent_joints: [left_knee]")
    assert "silent_joints" in text
    broken = tmp_path / "configs" / "silent.yaml"
    broken.parent.mkdir()
    broken.write_text(text)
    (tmp_path / "statecharts").symlink_to(ROOT / "statecharts")
    r = bar_run(str(broken), "--script", DOCUMENTED)
    assert r.returncode == 1, r.stdout + r.stderr
    named = [line for line in r.stderr.splitlines() if "left_knee" in line]
    assert len(named) == 1, r.stderr
    assert "1 of 23 motors did not answer enter-motor-mode" in named[0]
    assert "left_knee (can0 id 0x04 DM10010L)" in named[0]
    assert "start in" not in r.stdout  # nothing was started, nothing moved
    assert "Traceback" not in r.stderr


def test_a_firmware_process_killed_mid_run_drops_to_damping_on_the_first_late_tick() -> None:
    report = validate_path(CONFIG)
    assert report.loaded is not None and report.chart is not None
    stack = build_stack(report.loaded, clock=WallClock(), chart=report.chart)
    hw = stack.hardware
    assert isinstance(hw, MitCanHardware) and isinstance(hw.sim, FirmwareProcesses)
    can0 = [m.index for m in hw.motors if m.bus == "can0"]
    loop = ControlLoop(stack)
    mm = stack.mode_manager
    ticks: list[float] = []
    killed: list[float] = []
    last_reply: list[float] = []

    def operator(t: float) -> None:
        ticks.append(t)
        if killed:
            if mm.state == "damping" and not last_reply:
                last_reply.append(float(np.min(hw.state.last_update[can0])))
                mm.trigger("quit")
        elif mm.state == "zero_torque":
            mm.trigger("damp")
        elif mm.state == "damping" and stack.safety.status.ok:
            mm.trigger("load")  # again, if this loaded machine made a motor late before
        elif mm.state == "standby" and t > ticks[0] + 0.5:
            hw.sim.kill("can0")  # type: ignore[union-attr]
            killed.append(t)

    try:
        WallClockRun(loop, Pacer(loop.period), duration=15.0, after_tick=operator).run()
    finally:
        loop.stop()
    assert killed, (f"standby was never reached: {mm.transitions[:4]} {mm.refusals[:4]} "
                    f"{stack.safety.status.message} {hw.faults.history[:3]}")
    fault = [r for r in mm.transitions if r.event == "safety_fault" and r.t > killed[0]]
    assert fault and (fault[0].source, fault[0].target) == ("standby", "damping")
    joints = {hw.motors[i].joint for i in can0}
    assert any(j in fault[0].cause for j in joints), fault[0].cause
    # The motors were judged silent on the first tick past the reply timeout after their
    # last reply, and damping came in that tick or the next: within timeout + one tick.
    timeout = hw.spec.reply_timeout_ms / 1000.0
    deadline = last_reply[0] + timeout
    t_fault = fault[0].t
    assert t_fault > deadline
    assert len([t for t in ticks if deadline < t < t_fault]) <= 1
    first_late = min(t for t in ticks if t > deadline)
    # Each motor of can0 is named once, with its bus and id; the others stay healthy.
    named = [e for e in hw.faults.history if e.message and e.t > killed[0]]
    assert named and abs(named[0].t - first_late) < 1e-3  # that tick (its own clock reading)
    assert sorted(e.joint for e in named) == sorted(hw.motors[i].joint for i in can0)
    assert all(e.message.startswith("no reply for") and "can0 id 0x0" in e.motor
               for e in named)
    assert len(named) == len(can0)
    assert "17 confirmed; no answer from left_hip_pitch (can0 id 0x01 DM10010L)" in hw.exit_report
    assert not hw.sim.processes["can0"].alive


CHILD = """
import sys, time
sys.path.insert(0, {tests!r})
from bar.hardware.mit import MitCanHardwareSpec
from test_mit_can_driver import JOINTS, MOTORS
h = MitCanHardwareSpec.model_validate({{"interface": "virtual", "motors": MOTORS}}).create(
    JOINTS, {root!r})
h.start()
print(" ".join(str(p) for p in h.sim.pids.values()), flush=True)
time.sleep(60)
"""


def test_firmware_processes_die_with_their_driver_even_on_sigkill() -> None:
    code = textwrap.dedent(CHILD.format(tests=str(Path(__file__).parent), root=str(ROOT)))
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT,
                            env=os.environ | {"PYTHONPATH": str(ROOT)})
    assert proc.stdout is not None
    line = proc.stdout.readline()
    pids = [int(p) for p in line.split()]
    assert len(pids) == 3, line + (proc.stderr.read() if proc.stderr else "")
    assert not any(gone(p) for p in pids)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=20)
    assert wait_until_gone(pids) == []
