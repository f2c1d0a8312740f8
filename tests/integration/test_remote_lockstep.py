"""bar sim's lockstep with a remote runner: waits only for steps the runner answers, sends
the state again while an answer is late, stops waiting for a runner that went away, ends
the run with an error (the robot soft) past its bound, and gives the same session on an
idle and a loaded machine, and whether the runner process (started in the background)
comes up before or after the moment it is first needed."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import pytest
from loopback import ROOT, on_free_port
from policy_helpers import free_port, robot_file
from stop_helpers import ENV, gone, kill_if_alive, read_until, runner_of, wait_for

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


def session(tmp_path: Path, name: str, *options: str) -> dict[str, Any]:
    """Run the short session with ``bar sim`` on a free port; its summary."""
    config = on_free_port(ROOT / "configs" / "bar_lite.yaml", tmp_path / name)
    summary = tmp_path / f"{name}.json"
    result = subprocess.run([*BAR, "sim", str(config), "--quiet", "--script", SHORT_SESSION,
                             "--summary", str(summary), *options], capture_output=True,
                            text=True, timeout=RUN_BOUND_S, cwd=ROOT)
    assert result.returncode == 0, result.stdout + result.stderr
    return json.loads(summary.read_text())  # type: ignore[no-any-return]


WAITING = "waiting for the policy runner to come up"  # bar -v sim's log when it stands still


def sim_holding_the_runner(tmp_path: Path, name: str, *options: str,
                           until: str = WAITING) -> tuple[subprocess.Popen[str], int, Path]:
    """``bar -v sim`` of the short session with its runner process stopped (SIGSTOP) as soon
    as it is spawned, long before it can come up; read its log until ``until``."""
    config = on_free_port(ROOT / "configs" / "bar_lite.yaml", tmp_path / name)
    summary = tmp_path / f"{name}.json"
    proc = subprocess.Popen([*BAR, "-v", "sim", str(config), "--quiet", "--script",
                             SHORT_SESSION, "--summary", str(summary), *options], cwd=ROOT,
                            env=ENV, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    runner = wait_for("the policy runner process", lambda: runner_of(proc.pid))
    assert isinstance(runner, int)
    os.kill(runner, signal.SIGSTOP)
    try:
        if until:
            read_until(proc.stderr, until)
    except BaseException:
        kill_if_alive(runner)
        kill_if_alive(proc.pid)
        raise
    return proc, runner, summary


def finish(proc: subprocess.Popen[str], runner: int) -> tuple[int, str, str]:
    """Wait for bar sim; its status and output (the runner, if still there, is killed)."""
    try:
        out, err = proc.communicate(timeout=RUN_BOUND_S)
        wait_for("the runner to end with bar sim", lambda: gone(runner), timeout=60)
        return proc.returncode, out, err
    finally:
        kill_if_alive(proc.pid)
        kill_if_alive(runner)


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


def test_the_session_is_the_same_whether_the_runner_comes_up_before_or_after_it_is_needed(
        tmp_path: Path) -> None:
    # Runner first: the token is waited for before the session begins (the old order).
    first = session(tmp_path, "upfront", "--runner-start", "upfront")
    assert first["extra"]["remote_runner"]["lockstep"]["start_wait_s"] == 0.0
    # Runner after: held stopped until the simulation stands still waiting for it at
    # START_REMOTE, then let go.
    proc, runner, summary_path = sim_holding_the_runner(tmp_path, "held")
    os.kill(runner, signal.SIGCONT)
    code, out, err = finish(proc, runner)
    assert code == 0, out + err
    after = json.loads(summary_path.read_text())
    remote = after["extra"]["remote_runner"]
    assert remote["started_in_background"] and remote["lockstep"]["start_wait_s"] > 0
    assert "the policy runner came up; the simulation waited" in err
    assert what_happened(after) == what_happened(first)
    assert what_happened(first)["accepted"] == 25 and first["final_state"] == "finished"


def test_a_runner_process_that_dies_before_it_comes_up_ends_the_run_with_an_error_soft(
        tmp_path: Path) -> None:
    proc, runner, summary_path = sim_holding_the_runner(tmp_path, "killed", until="")
    os.kill(runner, signal.SIGKILL)  # dies for real, long before its liveliness token
    code, out, err = finish(proc, runner)
    assert code == 1, out + err
    assert "Traceback" not in out + err
    assert "the policy runner was needed at t = 4.3" in out
    assert "bar policy run exited with status -9 before it came up" in out
    summary = json.loads(summary_path.read_text())
    assert summary["final_state"] == "damping"  # the fallback, followed by the chart
    assert [f["failed"] for f in summary["fallbacks"]] == [CONTROLLER]
    remote = summary["extra"]["remote_runner"]
    assert remote["came_up_after_s"] is None and remote["commands_accepted"] == 0


def test_a_runner_process_that_never_comes_up_ends_the_run_past_the_bound_soft(
        tmp_path: Path) -> None:
    proc, runner, summary_path = sim_holding_the_runner(tmp_path, "stuck",
                                                        "--runner-timeout", "0.5")
    code, out, err = finish(proc, runner)  # stopped throughout: bar sim kills it at the end
    assert code == 1, out + err
    assert "Traceback" not in out + err
    assert "did not come up within 0.5 s of wall time of being needed" in out
    summary = json.loads(summary_path.read_text())
    assert summary["final_state"] == "damping"
    assert [f["failed"] for f in summary["fallbacks"]] == [CONTROLLER]
    lockstep = summary["extra"]["remote_runner"]["lockstep"]
    assert lockstep["timeouts"] == 1 and lockstep["waits"] == 0


def test_ctrl_c_while_the_simulation_waits_for_the_runner_to_come_up_ends_the_run_at_once(
        tmp_path: Path) -> None:
    # --runner-timeout 600: only the signal can end this wait within the test's bounds.
    proc, runner, summary_path = sim_holding_the_runner(tmp_path, "interrupted",
                                                        "--runner-timeout", "600")
    proc.send_signal(signal.SIGINT)
    code, out, err = finish(proc, runner)
    assert code == 130, out + err
    assert "Traceback" not in out + err
    assert "the run ended early" in out
    summary = json.loads(summary_path.read_text())
    assert not summary["error"] and summary["extra"]["remote_runner"]["lockstep"]["timeouts"] == 0


def test_bar_sim_ends_with_an_error_and_the_robot_soft_when_the_runner_never_answers(
        tmp_path: Path) -> None:
    # The runner listens for joint states on a topic the stack never publishes: it is up
    # (its liveliness token is there, waited for before the session) but never answers.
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
                             "--runner-timeout", "0.5", "--runner-start", "upfront",
                             "--summary", str(summary_path)],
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
