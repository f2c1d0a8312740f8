"""bar sim's lockstep with a remote runner: waits only for steps the runner answers, sends
the state again while an answer is late, stops waiting for a runner that went away, ends
the run with an error (the robot soft) past its bound, and gives the same session on an
idle and a loaded machine."""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import pytest
from loopback import ROOT, on_free_port
from policy_helpers import free_port, robot_file

from bar.runtime import ControlLoop, build_stack
from bar.runtime.lockstep import RemoteLockstep
from bar.validation import validate_path

CONTROLLER = "remote_policy_controller"
BAR = [sys.executable, "-m", "bar.cli.main"]
RUN_BOUND_S = 300.0  # generous: a bound on waiting for bar sim, never an assertion on speed


def remote_loop(tmp_path: Path, alive: object, wait_s: float,
                resend: object = None) -> tuple[ControlLoop, RemoteLockstep]:
    """bar_lite in MuJoCo in ``remote`` with a lockstep whose runner never answers."""
    report = validate_path(robot_file(tmp_path, free_port()))
    assert report.loaded is not None and report.chart is not None, report.problems
    stack = build_stack(report.loaded, chart=report.chart)
    loop = ControlLoop(stack)
    lockstep = RemoteLockstep(stack, CONTROLLER, 0.02, alive, wait_s=wait_s,  # type: ignore[arg-type]
                              resend=resend, resend_s=0.01)  # type: ignore[arg-type]
    loop.after_write.append(lockstep)
    loop.start()
    for intent in ("damp", "load"):
        assert stack.mode_manager.trigger(intent).success
    for _ in range(round(4.1 * stack.update_rate)):
        loop.tick()
    assert stack.mode_manager.trigger("start_remote").success
    return loop, lockstep


def test_a_runner_that_never_answers_is_sent_the_state_again_then_the_run_fails_soft(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    resends: list[int] = []
    loop, lockstep = remote_loop(tmp_path, lambda: True, wait_s=0.3,
                                 resend=lambda: resends.append(1))
    try:
        for _ in range(50):  # five policy steps: one wait, then no more
            loop.tick()
        assert lockstep.stats.timeouts == 1 and lockstep.stats.waits == 1
        assert len(resends) == lockstep.stats.resends >= 2  # 10 ms, then doubling
        assert "did not answer the joint state of t = " in lockstep.error
        assert any(r.levelname == "ERROR" and "did not answer" in r.getMessage()
                   for r in caplog.records)
        stack = loop.stack
        # As on any controller fault: the manager fell back, the chart followed, soft.
        assert [f.failed for f in loop.fallbacks] == [CONTROLLER]
        assert stack.mode_manager.state == "damping"
        assert stack.manager.controller("damping_controller").lifecycle_state.value == "active"
    finally:
        lockstep.close()
        loop.stop()


def test_a_runner_that_goes_away_mid_wait_ends_the_wait_without_error(tmp_path: Path) -> None:
    there = threading.Event()
    there.set()
    loop, lockstep = remote_loop(tmp_path, there.is_set, wait_s=120.0)
    timer = threading.Timer(0.3, there.clear)
    timer.start()
    try:
        for _ in range(20):
            loop.tick()
        assert lockstep.stats.waits == 1 and lockstep.stats.skipped_not_alive >= 1
        assert lockstep.stats.timeouts == 0 and not lockstep.error
    finally:
        timer.cancel()
        lockstep.close()
        loop.stop()


# A short form of bar sim's default session: LOAD, standby, START_REMOTE (the runner in a
# second process) for 0.5 s, DAMP, QUIT.
SHORT_SESSION = "0.1:damp,0.2:load,4.3:start_remote,4.8:damp,4.9:quit"


def session(tmp_path: Path, name: str) -> dict[str, Any]:
    """Run the short session with ``bar sim`` on a free port; its summary."""
    config = on_free_port(ROOT / "configs" / "bar_lite.yaml", tmp_path / name)
    summary = tmp_path / f"{name}.json"
    result = subprocess.run([*BAR, "sim", str(config), "--quiet", "--script", SHORT_SESSION,
                             "--summary", str(summary)], capture_output=True, text=True,
                            timeout=RUN_BOUND_S, cwd=ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    return json.loads(summary.read_text())  # type: ignore[no-any-return]


def what_happened(summary: dict[str, Any]) -> dict[str, Any]:
    """What must not depend on the machine's load: transitions and command counts."""
    remote = summary["extra"]["remote_runner"]
    assert remote["mode"] == "process", remote["note"]
    return {"transitions": summary["transitions"], "final_state": summary["final_state"],
            "fallbacks": summary["fallbacks"], "safety_events": summary["safety_events"],
            "accepted": remote["commands_accepted"], "rejected": remote["commands_rejected"],
            "stale_events": remote["stale_events"],
            "answered": remote["lockstep"]["waits"] + remote["lockstep"]["answered_before_wait"]}


def test_the_session_is_the_same_with_a_process_burning_cpu_beside_it(tmp_path: Path) -> None:
    idle = what_happened(session(tmp_path, "idle"))
    burner = subprocess.Popen([sys.executable, "-c", "while True: pass"])
    try:
        loaded = what_happened(session(tmp_path, "loaded"))
    finally:
        burner.kill()
        burner.wait()
    assert idle["accepted"] == idle["answered"] == 25  # 4.30 … 4.78: every policy step
    assert idle["stale_events"] == 0 and idle["final_state"] == "finished"
    assert loaded == idle


def test_bar_sim_ends_with_an_error_and_the_robot_soft_when_the_runner_never_answers(
        tmp_path: Path) -> None:
    # The runner listens for joint states on a topic the stack never publishes: it is up
    # (its liveliness token is there) but never answers.
    config = on_free_port(ROOT / "configs" / "bar_lite.yaml", tmp_path)
    text = config.read_text()
    text = text.replace("  controller: remote_policy_controller\n",
                        "  controller: remote_policy_controller\n"
                        "  joint_state_topic: /lite/joint_states_elsewhere\n", 1)
    text = text.replace("transport:\n", "transport:\n"
                        "  types: {/lite/joint_states_elsewhere: JointState}\n", 1)
    config.write_text(text)
    summary_path = tmp_path / "s.json"
    result = subprocess.run([*BAR, "sim", str(config), "--quiet", "--script", SHORT_SESSION,
                             "--runner-timeout", "0.5", "--summary", str(summary_path)],
                            capture_output=True, text=True, timeout=RUN_BOUND_S, cwd=ROOT)
    assert result.returncode == 1, result.stdout + result.stderr
    assert "Traceback" not in result.stderr
    assert "error: the policy runner did not answer the joint state of t = 4.3" in result.stdout
    summary = json.loads(summary_path.read_text())
    assert "within 0.5 s of wall time" in summary["error"]
    assert summary["final_state"] == "damping"  # the fallback, followed by the chart
    assert [f["failed"] for f in summary["fallbacks"]] == [CONTROLLER]
    lockstep = summary["extra"]["remote_runner"]["lockstep"]
    assert lockstep["timeouts"] == 1 and lockstep["resends"] >= 1
