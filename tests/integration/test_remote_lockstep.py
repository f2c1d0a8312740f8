"""bar sim's lockstep with a remote runner: waits only for steps the runner answers, stops
waiting for a runner that went away, gives up (once, loudly) on one that does not answer."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest
from policy_helpers import free_port, robot_file

from bar.runtime import ControlLoop, build_stack
from bar.runtime.lockstep import RemoteLockstep
from bar.validation import validate_path

CONTROLLER = "remote_policy_controller"


def remote_loop(tmp_path: Path, alive: object, wait_s: float) -> tuple[ControlLoop,
                                                                        RemoteLockstep]:
    """bar_lite in MuJoCo in ``remote`` with a lockstep whose runner never answers."""
    report = validate_path(robot_file(tmp_path, free_port()))
    assert report.loaded is not None and report.chart is not None, report.problems
    stack = build_stack(report.loaded, chart=report.chart)
    loop = ControlLoop(stack)
    lockstep = RemoteLockstep(stack, CONTROLLER, 0.02, alive, wait_s=wait_s)  # type: ignore[arg-type]
    loop.after_write.append(lockstep)
    loop.start()
    for intent in ("damp", "load"):
        assert stack.mode_manager.trigger(intent).success
    for _ in range(round(4.1 * stack.update_rate)):
        loop.tick()
    assert stack.mode_manager.trigger("start_remote").success
    return loop, lockstep


def test_a_connected_runner_that_never_answers_is_waited_for_once_then_given_up_on(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    loop, lockstep = remote_loop(tmp_path, lambda: True, wait_s=0.3)
    try:
        for _ in range(50):  # five policy steps
            loop.tick()
        assert lockstep.stats.timeouts == 1 and lockstep.stats.waits == 1
        assert "did not answer the joint state of t = " in caplog.text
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
        assert lockstep.stats.timeouts == 0
    finally:
        timer.cancel()
        lockstep.close()
        loop.stop()
