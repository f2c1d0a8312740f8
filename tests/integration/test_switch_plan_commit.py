"""Plan, then commit, on the whole bar_lite stack (mock hardware, simulated time).

The chart's validator asks the real controller manager for a plan and the transition's
action commits it. A refusal must leave everything as it was; a commit that fails (a
controller's ``on_activate`` errs) must leave the chart where the robot really is; and an
emergency goes soft through ``ControllerManager.go_soft`` in one order for every caller.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bar.control import LifecycleState, ReturnType
from bar.hardware import MockHardware, MockHardwareSpec
from bar.modes.machine import soft_candidates
from bar.runtime import ControlLoop, Stack, build_stack
from bar.transport import latched
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[2]
REPORT = validate_path(ROOT / "configs/bar_lite.yaml")
assert REPORT.loaded is not None and REPORT.chart is not None, REPORT.problems
LOADED, CHART = REPORT.loaded, REPORT.chart
HOOKS = ("on_configure", "on_activate", "on_deactivate", "on_cleanup")


class Rig:
    """A started stack whose every controller hook call is journaled."""

    def __init__(self) -> None:
        robot = LOADED.robot
        self.hw = MockHardware(MockHardwareSpec(), robot.joint_names,
                               [j.effort_limit for j in robot.joints])
        self.stack: Stack = build_stack(LOADED, hardware=self.hw, chart=CHART)
        self.loop = ControlLoop(self.stack)
        self.loop.start()
        self.journal: list[tuple[str, str]] = []
        cm = self.stack.manager
        for info in cm.list_controllers():
            ctrl = cm.controller(info.name)
            for hook in HOOKS:
                setattr(ctrl, hook, self._journaled(info.name, hook, getattr(ctrl, hook)))

    def _journaled(self, name: str, hook: str, fn: Any) -> Any:
        def call() -> ReturnType:
            self.journal.append((name, hook))
            return fn()  # type: ignore[no-any-return]

        return call

    def fail_activation(self, name: str) -> None:
        """From now on ``name``'s on_activate returns ERROR (still journaled)."""
        def refuse() -> ReturnType:
            self.journal.append((name, "on_activate"))
            return ReturnType.ERROR

        self.stack.manager.controller(name).on_activate = refuse  # type: ignore[method-assign]

    def mode_controllers(self) -> list[str]:
        return self.stack.manager.mode_controllers()

    def snapshot(self) -> tuple[Any, ...]:
        cm, mm = self.stack.manager, self.stack.mode_manager
        return ({i.name: i.state for i in cm.list_controllers()}, cm.active_controllers(),
                cm.table.commands.copy(), mm.state, list(mm.transitions))

    def trigger(self, intent: str) -> Any:
        result = self.stack.mode_manager.trigger(intent)
        self.loop.tick()
        return result


@pytest.fixture
def rig() -> Iterator[Rig]:
    r = Rig()
    r.loop.tick()
    yield r
    r.loop.stop()


def same(a: tuple[Any, ...], b: tuple[Any, ...]) -> bool:
    return a[:2] == b[:2] and np.array_equal(a[2], b[2]) and a[3:] == b[3:]


def test_a_refused_plan_leaves_chart_manager_and_controllers_unchanged(rig: Rig) -> None:
    assert rig.trigger("damp").success
    cm = rig.stack.manager
    assert cm.cleanup_controller("standby_controller") is ReturnType.OK  # cannot be activated
    rig.loop.tick()
    rig.journal.clear()
    before = rig.snapshot()
    result = rig.stack.mode_manager.trigger("load")
    assert not result.success
    assert result.message == ("load refused: switch refused: cannot activate "
                              "standby_controller: it is unconfigured, not configured")
    assert same(rig.snapshot(), before)
    assert rig.journal == []  # no hook of any controller was called


def test_a_commit_that_fails_leaves_the_chart_where_the_robot_is(rig: Rig) -> None:
    assert rig.trigger("damp").success
    rig.fail_activation("standby_controller")
    rig.journal.clear()
    transitions = list(rig.stack.mode_manager.transitions)
    result = rig.trigger("load")
    assert not result.success
    assert "standby_controller failed to activate" in result.message
    # the manager rolled back to damping, and the chart is there with it
    assert rig.mode_controllers() == ["damping_controller"]
    assert rig.stack.mode_manager.state == "damping"
    assert rig.stack.mode_manager.transitions == transitions
    assert rig.journal == [("damping_controller", "on_deactivate"),
                           ("standby_controller", "on_activate"),
                           ("damping_controller", "on_activate")]
    assert rig.stack.manager.controller("standby_controller").lifecycle_state is \
        LifecycleState.INACTIVE


def test_a_safety_fault_whose_damping_fails_goes_soft_to_zero_torque_and_the_chart_follows(
    rig: Rig,
) -> None:
    assert rig.trigger("damp").success
    assert rig.trigger("load").success
    assert rig.mode_controllers() == ["standby_controller"]
    rig.fail_activation("damping_controller")
    rig.hw.q[0] = 50.0  # far past the joint's limit: the safety monitor faults
    rig.loop.tick()
    mm = rig.stack.mode_manager
    assert not rig.stack.safety.status.ok
    # The chart's safety edge planned damping; its commit failed and rolled back to
    # standby; the mode manager then went soft: damping (fails again), zero torque holds.
    assert rig.mode_controllers() == ["zero_torque_controller"]
    assert mm.state == "zero_torque"
    assert [(r.source, r.target, r.event) for r in mm.transitions[-2:]] == [
        ("standby", "damping", "fallback"), ("damping", "zero_torque", "fallback")]


def test_the_loops_containment_goes_soft_in_the_same_order(
    rig: Rig, monkeypatch: pytest.MonkeyPatch,
) -> None:
    assert rig.stack.soft_controllers == soft_candidates(CHART) == (
        "damping_controller", "zero_torque_controller")
    assert rig.trigger("damp").success
    assert rig.trigger("load").success
    rig.fail_activation("damping_controller")
    sub = rig.stack.bus.subscribe("/control_mode", qos=latched())

    def crash(t: float) -> None:
        raise RuntimeError("mode manager bug")

    monkeypatch.setattr(rig.stack.mode_manager, "tick", crash)
    rig.loop.tick()
    assert rig.loop.mode_manager_failure == "RuntimeError: mode manager bug"
    assert rig.mode_controllers() == ["zero_torque_controller"]
    failed = [m for m in sub.take() if m.state == "mode_manager_failed"]
    assert failed and failed[-1].active_controller == "zero_torque_controller"
