"""The rules of a manual controller switch (bar.introspect.switch), on a real stack.

In process, between ticks, as the server's control-thread hand-off calls it.
"""

from __future__ import annotations

from pathlib import Path

from policy_helpers import free_port, robot_file

from bar.introspect.switch import plan_switch
from bar.runtime import ControlLoop, build_stack
from bar.validation import validate_path

EXTRA = """    wrist_damping_controller:
      type: bar/DampingController
      params:
        joints: [left_wrist_roll]
        damping: [0.5]

    damping_controller:
"""


def _loop(tmp_path: Path, manual: bool) -> ControlLoop:
    config = robot_file(tmp_path, free_port(), edits=(("    damping_controller:\n", EXTRA),))
    if manual:
        config.write_text(config.read_text().replace(
            "mode_manager:\n", "mode_manager:\n  manual_switching: true\n", 1))
    report = validate_path(config)
    assert report.loaded is not None and report.chart is not None, report.problems
    loop = ControlLoop(build_stack(report.loaded, chart=report.chart))
    loop.start()
    loop.tick()
    return loop


def test_refused_unless_the_robot_file_allows_manual_switching(tmp_path: Path) -> None:
    loop = _loop(tmp_path, manual=False)
    plan = plan_switch(loop, ["joint_state_broadcaster"], [], strict=True)
    assert not plan.ok
    assert "manual switching is off for bar_lite" in plan.message
    assert "mode_manager.manual_switching: true" in plan.message


def test_a_mode_controller_becomes_the_intent_that_leads_to_it(tmp_path: Path) -> None:
    loop = _loop(tmp_path, manual=True)
    plan = plan_switch(loop, ["damping_controller"], ["zero_torque_controller"], strict=True)
    assert (plan.ok, plan.intent) == (True, "damp")
    assert loop.stack.manager.active_controllers() == ["joint_state_broadcaster",
                                                       "zero_torque_controller"]  # not yet
    plan = plan_switch(loop, ["standby_controller"], [], strict=True)
    assert not plan.ok and "no operator intent from zero_torque" in plan.message


def test_mode_and_other_controllers_are_not_mixed_and_one_mode_at_a_time(tmp_path: Path) -> None:
    loop = _loop(tmp_path, manual=True)
    mixed = plan_switch(loop, ["damping_controller", "wrist_damping_controller"], [], True)
    assert not mixed.ok and "separate requests" in mixed.message
    two = plan_switch(loop, ["damping_controller", "standby_controller"], [], True)
    assert not two.ok and "one at a time" in two.message


def test_a_controller_that_would_command_joints_is_refused_during_a_fault(tmp_path: Path) -> None:
    loop = _loop(tmp_path, manual=True)
    loop.stack.safety.inject("tilt")
    loop.tick()
    plan = plan_switch(loop, ["wrist_damping_controller"], [], strict=True)
    assert not plan.ok and "safety fault" in plan.message
    loop.stack.safety.clear_injected()
    loop.tick()
    plan = plan_switch(loop, ["wrist_damping_controller"], [], strict=True)
    # Now the manager decides: the wrist's interfaces are held by zero_torque_controller.
    assert not plan.ok and "safety fault" not in plan.message
    assert "zero_torque_controller" in plan.message


def test_best_effort_drops_unknown_names_to_deactivate(tmp_path: Path) -> None:
    loop = _loop(tmp_path, manual=True)
    plan = plan_switch(loop, [], ["joint_state_broadcaster", "ghost"], strict=False)
    assert plan.ok and plan.deactivated == ["joint_state_broadcaster"]
    strict = plan_switch(loop, [], ["ghost"], strict=True)
    assert not strict.ok and "no controller ghost" in strict.message
