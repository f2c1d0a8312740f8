"""ControllerManager.go_soft (one rule for every emergency) and read (the state table)."""

from __future__ import annotations

import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from control_rig import Clock, N, add, states_of, step, zero_command_after_clamp
from failing_controllers import JOURNAL

from bar.control import (
    EFFORT,
    POSITION,
    VELOCITY,
    ControllerManager,
    ControllerRegistry,
    JointLimits,
)
from bar.hardware.base import HardwareState
from bar.modes.machine import soft_candidates
from bar.modes.spec import parse_chart
from bar.transport import Bus

ROOT = Path(__file__).resolve().parents[3]
SHIPPED = (ROOT / "statecharts/mode_manager.yaml").read_text()


def make_robot(cm: ControllerManager, failing: tuple[str, ...] = ()) -> ControllerManager:
    """The shipped chart's controllers, stiff ``standby_controller`` active.

    Those named in ``failing`` are controllers whose ``on_activate`` returns ERROR.
    """
    def kind(name: str, type_name: str) -> str:
        return "test/FailedActivate" if name in failing else type_name

    add(cm, "joint_state_broadcaster", "bar/JointStateBroadcaster")
    add(cm, "zero_torque_controller", kind("zero_torque_controller", "bar/ZeroTorqueController"))
    add(cm, "damping_controller", kind("damping_controller", "test/Recording"), value=0.5,
        fallbacks=["zero_torque_controller"])
    add(cm, "standby_controller", value=0.3, fallbacks=["damping_controller"])
    assert cm.switch_controller(activate=["joint_state_broadcaster", "standby_controller"]).ok
    JOURNAL.clear()
    return cm


@pytest.fixture
def robot(cm: ControllerManager) -> ControllerManager:
    return make_robot(cm)


def mode(cm: ControllerManager) -> list[str]:
    return [c for c in cm.active_controllers() if cm.holds_commands(c)]


# ------------------------------------------------------------ the candidates
def chart(error_controller: str | None, initial_controller: str | None,
          error_is_initial: bool = False) -> str:
    """The shipped chart with its error and initial states' controllers replaced."""
    text = SHIPPED
    for state, controller in (("damping", error_controller),
                              ("zero_torque", initial_controller)):
        line = f"      controller: {state}_controller\n"  # the first is the state's own
        assert line in text
        text = text.replace(line, f"      controller: {controller}\n" if controller else "", 1)
    if error_is_initial:
        text = text.replace("error_state: damping", "error_state: zero_torque")
    return text


@pytest.mark.parametrize("error,initial,same,expected", [
    ("damping_controller", "zero_torque_controller", False,
     ("damping_controller", "zero_torque_controller")),
    (None, "zero_torque_controller", False, ("zero_torque_controller",)),
    ("damping_controller", None, False, ("damping_controller",)),
    (None, None, False, ()),
    ("damping_controller", "zero_torque_controller", True, ("zero_torque_controller",)),
], ids=["both", "no-error-controller", "no-initial-controller", "neither",
        "error-is-initial"])
def test_soft_candidates_are_the_error_states_controller_then_the_initial_states(
    error: str | None, initial: str | None, same: bool, expected: tuple[str, ...],
) -> None:
    assert soft_candidates(parse_chart(chart(error, initial, same))) == expected


# --------------------------------------------------------------- the order
@pytest.mark.parametrize("error,initial,failing,lands", [
    # error state present: damping first, whatever the initial state is
    ("damping_controller", "zero_torque_controller", (), "damping_controller"),
    ("damping_controller", None, (), "damping_controller"),
    # damping cannot take over: zero torque, if the initial state is soft
    ("damping_controller", "zero_torque_controller", ("damping_controller",),
     "zero_torque_controller"),
    # error state has no controller: the initial state's
    (None, "zero_torque_controller", (), "zero_torque_controller"),
    # nothing soft can take over, or nothing named: every mode controller off, joints limp
    ("damping_controller", None, ("damping_controller",), ""),
    ("damping_controller", "zero_torque_controller",
     ("damping_controller", "zero_torque_controller"), ""),
    (None, None, (), ""),
])
def test_go_soft_order_under_each_chart_shape(
    cm: ControllerManager, error: str | None, initial: str | None,
    failing: tuple[str, ...], lands: str,
) -> None:
    robot = make_robot(cm, failing)
    candidates = soft_candidates(parse_chart(chart(error, initial)))
    landed = robot.go_soft("test", candidates)
    assert landed == lands
    assert mode(robot) == ([lands] if lands else [])
    assert states_of(robot)["standby_controller"] == "inactive"  # never left stiff
    assert "joint_state_broadcaster" in robot.active_controllers()  # not a mode controller
    if not lands:
        step(robot, Clock())
        assert np.array_equal(robot.table.commands, zero_command_after_clamp())


def test_go_soft_on_a_soft_controller_already_changes_nothing(
    robot: ControllerManager,
) -> None:
    assert robot.switch_controller(activate=["zero_torque_controller"],
                                   deactivate=["standby_controller"]).ok
    JOURNAL.clear()
    before = states_of(robot)
    # zero torque is soft too: it is not traded for damping in an emergency
    assert robot.go_soft("test", ("damping_controller", "zero_torque_controller")) == \
        "zero_torque_controller"
    assert states_of(robot) == before and JOURNAL == []


def test_go_soft_skips_a_candidate_that_is_not_loaded(robot: ControllerManager) -> None:
    assert robot.go_soft("test", ("no_such_controller", "zero_torque_controller")) == \
        "zero_torque_controller"
    assert mode(robot) == ["zero_torque_controller"]


def test_go_soft_keeps_a_candidate_active_beside_a_stiff_one_and_drops_the_stiff_one(
    cm: ControllerManager,
) -> None:
    add(cm, "stiff_left", joints=["j0", "j1"])
    add(cm, "soft_right", joints=["j2", "j3"], interfaces=["damping"])
    assert cm.switch_controller(activate=["stiff_left", "soft_right"]).ok
    assert cm.go_soft("test", ("soft_right",)) == "soft_right"
    assert mode(cm) == ["soft_right"]


# -------------------------------------------------------------------- read
def measured(n: int, stacked: bool, seed: int = 0) -> HardwareState:
    rng = np.random.default_rng(seed)
    if stacked:
        s = HardwareState.zeros(n)
        s.stacked[:] = rng.normal(size=(3, n))  # type: ignore[index]
        return s
    return HardwareState(rng.normal(size=n), rng.normal(size=n), rng.normal(size=n))


def expected_table(s: HardwareState) -> np.ndarray:
    out = np.zeros((len(s.position), 3))
    out[:, POSITION], out[:, VELOCITY], out[:, EFFORT] = s.position, s.velocity, s.effort
    return out


@pytest.mark.parametrize("stacked", [True, False], ids=["stacked", "separate"])
def test_read_copies_the_measured_state_into_the_table_exactly(
    cm: ControllerManager, stacked: bool,
) -> None:
    s = measured(N, stacked)
    cm.read(s)
    assert np.array_equal(cm.table.states, expected_table(s))
    assert not np.shares_memory(cm.table.states, s.position)  # a copy, not a view
    # in place, as a backend writes it: the next read sees the new values
    s.position += 1.0
    s.effort[2] = -7.5
    cm.read(s)
    assert np.array_equal(cm.table.states, expected_table(s))


def test_read_follows_a_backend_that_replaces_its_arrays(cm: ControllerManager) -> None:
    s = measured(N, stacked=True)
    cm.read(s)
    s.velocity = np.full(N, 3.25)  # no longer a row of ``stacked``
    cm.read(s)
    assert np.array_equal(cm.table.states[:, VELOCITY], np.full(N, 3.25))
    assert np.array_equal(cm.table.states, expected_table(s))
    s.stacked = None
    s.position = np.arange(N, dtype=float)
    cm.read(s)
    assert np.array_equal(cm.table.states, expected_table(s))


def test_read_does_not_take_stacked_rows_in_the_wrong_order(cm: ControllerManager) -> None:
    stacked = np.arange(3.0 * N).reshape(3, N)
    s = HardwareState(position=stacked[1], velocity=stacked[0], effort=stacked[2],
                      stacked=stacked)
    cm.read(s)
    assert np.array_equal(cm.table.states[:, POSITION], stacked[1])
    assert np.array_equal(cm.table.states[:, VELOCITY], stacked[0])


def test_active_controllers_see_what_read_copied(robot: ControllerManager) -> None:
    s = measured(N, stacked=True, seed=3)
    robot.read(s)
    step(robot, Clock())
    assert np.array_equal(robot.controller("standby_controller").state, expected_table(s))


@pytest.mark.parametrize("stacked", [True, False], ids=["stacked", "separate"])
def test_read_allocates_no_buffer(registry: ControllerRegistry, stacked: bool) -> None:
    n = 200  # a copy of the table or of one column would be well over 1 kB
    limits = [JointLimits(f"j{i}", -1.0, 1.0, velocity_max=1.0, effort_max=1.0,
                          stiffness_max=1.0, damping_max=1.0) for i in range(n)]
    cm = ControllerManager(limits, 500.0, Bus(), Clock().now, registry)
    s = measured(n, stacked)
    cm.read(s)  # binds
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        for _ in range(2000):
            cm.read(s)
        after, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak - before < 1024
    assert after - before < 1024
    assert np.array_equal(cm.table.states, expected_table(s))
