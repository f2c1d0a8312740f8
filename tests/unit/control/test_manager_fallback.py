"""Fallback controllers: a controller that fails in update() is replaced in the same cycle."""

from __future__ import annotations

import numpy as np
import pytest
from control_rig import (
    JOINTS,
    PERIOD,
    Clock,
    add,
    bounds,
    states_of,
    step,
    zero_command_after_clamp,
)
from failing_controllers import JOURNAL

from bar.control import (
    DAMPING,
    POSITION,
    STIFFNESS,
    ControllerManager,
    FallbackEvent,
    LifecycleState,
)
from bar.msgs import JointState

FAILING = pytest.mark.parametrize(
    ("type_name", "reason"),
    [
        ("test/FailingUpdate", "update returned ReturnType.ERROR"),
        ("test/RaisingUpdate", "update raised ControllerExploded: update exploded"),
        ("test/NoneReturningUpdate", "update returned None"),
    ],
    ids=["returns-error", "raises", "returns-none"],
)

MEASURED = np.array([[0.1, 0.0, 0.0], [-0.2, 0.0, 0.0], [0.5, 0.0, 0.0], [0.3, 0.0, 0.0]])


@pytest.fixture
def robot(cm: ControllerManager) -> ControllerManager:
    """The seed's chain: primary → damping → zero torque, and a broadcaster, all configured."""
    add(cm, "jsb", "bar/JointStateBroadcaster")
    add(cm, "zero", "bar/ZeroTorqueController")
    add(cm, "damping", "bar/DampingController", fallbacks=["zero"], damping_scalar=2.5)
    cm.table.states[:] = MEASURED
    return cm


def start(cm: ControllerManager, primary: str) -> None:
    assert cm.switch_controller(activate=["jsb", primary]).ok


def damping_command() -> np.ndarray:
    """What the damping controller writes for MEASURED with damping_scalar 2.5."""
    expected = np.zeros((len(JOINTS), 5))
    expected[:, POSITION] = MEASURED[:, 0]
    expected[:, DAMPING] = 2.5
    return expected


@FAILING
def test_failing_update_falls_back_in_the_same_cycle(
    robot: ControllerManager, clock: Clock, type_name: str, reason: str
) -> None:
    add(robot, "primary", type_name, fallbacks=["damping"], value=0.2)
    start(robot, "primary")

    events = robot.update(1.0, PERIOD)

    assert events == [FallbackEvent(1.0, "primary", reason, ("damping",))]
    assert states_of(robot) == {"jsb": "active", "zero": "inactive", "damping": "active",
                                "primary": "inactive"}
    assert np.array_equal(robot.table.commands, damping_command()), (
        "the fallback's commands must be the ones handed to hardware this very cycle"
    )
    assert robot.fallback_events == events


def test_fallback_after_some_good_cycles_replaces_the_good_commands(
    robot: ControllerManager, clock: Clock
) -> None:
    add(robot, "primary", "test/FailingUpdate", fallbacks=["damping"], value=0.2, fail_after=3)
    start(robot, "primary")
    assert step(robot, clock, 3) == []
    assert np.all(robot.table.commands[:, STIFFNESS] == 0.2)
    events = step(robot, clock)
    assert [e.failed for e in events] == ["primary"]
    assert np.array_equal(robot.table.commands, damping_command())


@FAILING
def test_the_failed_controller_stays_inactive(
    robot: ControllerManager, clock: Clock, type_name: str, reason: str
) -> None:
    primary = add(robot, "primary", type_name, fallbacks=["damping"])
    start(robot, "primary")
    step(robot, clock)
    updates = primary.updates  # type: ignore[attr-defined]
    events = step(robot, clock, 10)
    assert events == []
    assert primary.lifecycle_state is LifecycleState.INACTIVE
    assert primary.updates == updates  # type: ignore[attr-defined]
    assert primary.calls[-1] == "on_deactivate"  # type: ignore[attr-defined]
    assert robot.active_controllers() == ["jsb", "damping"]


def test_the_broadcaster_keeps_running_through_a_fallback(
    robot: ControllerManager, clock: Clock
) -> None:
    add(robot, "primary", "test/RaisingUpdate", fallbacks=["damping"])
    start(robot, "primary")
    received: list[JointState] = []
    robot.bus.subscribe("/lite/joint_states", received.append)

    step(robot, clock, 3)

    assert robot.controller("jsb").lifecycle_state is LifecycleState.ACTIVE
    assert len(received) == 3, "one joint state per cycle, the fallback cycle included"
    assert received[0].name == list(JOINTS)
    assert np.array_equal(received[0].position, MEASURED[:, 0])


def test_fallback_chain_goes_on_when_the_fallback_fails_at_once(
    robot: ControllerManager, clock: Clock
) -> None:
    add(robot, "bad_fallback", "test/FailingUpdate", fallbacks=["zero"])
    add(robot, "primary", "test/RaisingUpdate", fallbacks=["bad_fallback"])
    start(robot, "primary")

    events = step(robot, clock)

    assert events == [FallbackEvent(0.0, "primary", "update raised ControllerExploded: "
                                    "update exploded", ("zero",))]
    assert states_of(robot)["bad_fallback"] == "inactive"
    assert states_of(robot)["primary"] == "inactive"
    assert robot.active_controllers() == ["jsb", "zero"]
    assert np.array_equal(robot.table.commands, zero_command_after_clamp())
    assert np.all(np.isfinite(robot.table.commands))


def test_fallback_chain_goes_on_when_the_fallback_refuses_to_activate(
    robot: ControllerManager, clock: Clock
) -> None:
    add(robot, "stubborn", "test/FailedActivate", fallbacks=["damping"])
    add(robot, "primary", "test/FailingUpdate", fallbacks=["stubborn"])
    start(robot, "primary")

    events = step(robot, clock)

    assert events[0].activated == ("damping",)
    assert robot.active_controllers() == ["jsb", "damping"]
    assert np.array_equal(robot.table.commands, damping_command())


def test_the_seed_chain_standby_damping_zero_torque(
    robot: ControllerManager, clock: Clock
) -> None:
    # damping fails too: the chain must end at zero torque, not at nothing.
    add(robot, "fragile_damping", "test/RaisingUpdate", fallbacks=["zero"])
    add(robot, "standby", "test/FailingUpdate", fallbacks=["fragile_damping"], fail_after=2)
    start(robot, "standby")
    assert step(robot, clock, 2) == []
    events = step(robot, clock)
    assert events[0].failed == "standby"
    assert events[0].activated == ("zero",)
    assert robot.active_controllers() == ["jsb", "zero"]


def test_several_fallbacks_are_all_activated(cm: ControllerManager, clock: Clock) -> None:
    add(cm, "legs_safe", joints=["j0", "j1"], value=0.4)
    add(cm, "arms_safe", joints=["j2", "j3"], value=0.6)
    add(cm, "whole", "test/FailingUpdate", fallbacks=["legs_safe", "arms_safe"])
    assert cm.switch_controller(activate=["whole"]).ok

    events = step(cm, clock)

    assert events[0].activated == ("legs_safe", "arms_safe")
    expected = np.clip(np.array([[0.4] * 5, [0.4] * 5, [0.6] * 5, [0.6] * 5]), *bounds())
    assert np.array_equal(cm.table.commands, expected)


def test_a_failure_with_no_fallback_goes_limp(cm: ControllerManager, clock: Clock) -> None:
    add(cm, "loner", "test/FailingUpdate", value=0.3, fail_after=1)
    assert cm.switch_controller(activate=["loner"]).ok
    step(cm, clock)
    events = step(cm, clock)
    assert events[0].activated == ()
    assert cm.active_controllers() == []
    assert np.array_equal(cm.table.commands, zero_command_after_clamp())


def test_a_fallback_cycle_does_not_loop_forever(cm: ControllerManager, clock: Clock) -> None:
    add(cm, "ping", "test/FailingUpdate", fallbacks=["pong"])
    add(cm, "pong", "test/FailingUpdate", fallbacks=["ping"])
    assert cm.switch_controller(activate=["ping"]).ok
    events = step(cm, clock)
    assert events[0].failed == "ping"
    assert events[0].activated == ()
    assert cm.active_controllers() == []
    assert np.all(np.isfinite(cm.table.commands))


def test_only_the_failing_controller_falls_back(cm: ControllerManager, clock: Clock) -> None:
    add(cm, "legs", joints=["j0", "j1"], value=0.4)
    add(cm, "arms_safe", joints=["j2", "j3"], value=0.6)
    add(cm, "arms", "test/FailingUpdate", joints=["j2", "j3"], fallbacks=["arms_safe"])
    assert cm.switch_controller(activate=["legs", "arms"]).ok
    step(cm, clock)
    assert cm.active_controllers() == ["legs", "arms_safe"]
    assert np.all(cm.table.commands[:2, :2] == 0.4)
    assert np.all(cm.table.commands[2:, 1:] == 0.6)


def test_two_failures_in_one_cycle_each_fall_back(cm: ControllerManager, clock: Clock) -> None:
    add(cm, "legs_safe", joints=["j0", "j1"], value=0.4)
    add(cm, "arms_safe", joints=["j2", "j3"], value=0.6)
    add(cm, "legs", "test/RaisingUpdate", joints=["j0", "j1"], fallbacks=["legs_safe"])
    add(cm, "arms", "test/FailingUpdate", joints=["j2", "j3"], fallbacks=["arms_safe"])
    assert cm.switch_controller(activate=["legs", "arms"]).ok
    events = step(cm, clock)
    assert [(e.failed, e.activated) for e in events] == [
        ("legs", ("legs_safe",)), ("arms", ("arms_safe",)),
    ]
    assert cm.active_controllers() == ["legs_safe", "arms_safe"]


# ---------------------------------------------------------------------- listeners


def test_fallback_listener_is_called_with_the_event(robot: ControllerManager, clock: Clock) -> None:
    add(robot, "primary", "test/FailingUpdate", fallbacks=["damping"])
    start(robot, "primary")
    heard: list[FallbackEvent] = []
    seen_active: list[list[str]] = []

    def listener(event: FallbackEvent) -> None:
        heard.append(event)
        seen_active.append(robot.active_controllers())

    robot.add_fallback_listener(listener)
    clock.t = 2.5
    step(robot, clock)
    assert heard == [FallbackEvent(2.5, "primary", "update returned ReturnType.ERROR",
                                   ("damping",))]
    assert seen_active == [["jsb", "damping"]], "the listener sees the switch already done"


def test_every_listener_is_called_once_per_fallback(robot: ControllerManager, clock: Clock) -> None:
    add(robot, "primary", "test/FailingUpdate", fallbacks=["damping"])
    start(robot, "primary")
    first: list[FallbackEvent] = []
    second: list[FallbackEvent] = []
    robot.add_fallback_listener(first.append)
    robot.add_fallback_listener(second.append)
    step(robot, clock, 5)
    assert len(first) == 1
    assert first == second


def test_a_raising_listener_does_not_break_the_cycle(
    robot: ControllerManager, clock: Clock
) -> None:
    add(robot, "primary", "test/FailingUpdate", fallbacks=["damping"])
    start(robot, "primary")
    heard: list[FallbackEvent] = []

    def broken(event: FallbackEvent) -> None:
        raise RuntimeError("mode manager bug")

    robot.add_fallback_listener(broken)
    robot.add_fallback_listener(heard.append)

    events = step(robot, clock)  # must not raise

    assert [e.failed for e in events] == ["primary"]
    assert [e.failed for e in heard] == ["primary"]
    assert np.array_equal(robot.table.commands, damping_command())


def test_a_primary_cannot_be_reactivated_while_its_fallback_is_missing(
    robot: ControllerManager, clock: Clock
) -> None:
    add(robot, "primary", fallbacks=["ghost"])
    result = robot.switch_controller(activate=["primary"])
    assert not result.ok
    assert "'ghost' is not loaded" in result.errors[0]


def test_a_failed_controller_can_be_activated_again_by_a_switch(
    robot: ControllerManager, clock: Clock
) -> None:
    primary = add(robot, "primary", "test/FailingUpdate", fallbacks=["damping"], fail_after=1)
    start(robot, "primary")
    step(robot, clock, 2)
    assert primary.lifecycle_state is LifecycleState.INACTIVE
    assert robot.switch_controller(activate=["primary"], deactivate=["damping"]).ok
    assert primary.lifecycle_state is LifecycleState.ACTIVE


# ------------------------------------------------- ros2_control's update() semantics


def test_a_fallback_list_naming_an_active_controller_keeps_it_and_activates_the_rest(
    robot: ControllerManager, clock: Clock
) -> None:
    # [damping, jsb] with jsb already active: jsb stays, damping comes (not: whole list refused).
    add(robot, "primary", "test/FailingUpdate", fallbacks=["damping", "jsb"])
    start(robot, "primary")
    JOURNAL.clear()

    events = step(robot, clock)

    assert events[0].activated == ("damping", "jsb")
    assert robot.active_controllers() == ["jsb", "damping"]
    assert ("jsb", "on_deactivate") not in JOURNAL and ("jsb", "on_activate") not in JOURNAL
    assert np.array_equal(robot.table.commands, damping_command())


def test_a_fallback_makes_room_by_deactivating_the_holder_of_its_interfaces(
    cm: ControllerManager, clock: Clock
) -> None:
    add(cm, "zero", "bar/ZeroTorqueController")
    add(cm, "damping", "bar/DampingController", fallbacks=["zero"], damping_scalar=2.5)
    add(cm, "legs", joints=["j0", "j1"], value=0.4)
    add(cm, "arms", "test/FailingUpdate", joints=["j2", "j3"], fallbacks=["damping"])
    assert cm.switch_controller(activate=["legs", "arms"]).ok
    heard: list[FallbackEvent] = []
    cm.add_fallback_listener(heard.append)

    events = step(cm, clock)

    assert events == [FallbackEvent(0.0, "arms", "update returned ReturnType.ERROR",
                                    ("damping",), ("legs",))]
    assert heard == events
    assert cm.active_controllers() == ["damping"], "not zero torque: damping got its joints"
    assert states_of(cm)["legs"] == "inactive"
    assert np.all(cm.table.commands[:, DAMPING] == 2.5)


def test_failures_in_one_cycle_are_all_deactivated_before_their_shared_fallback(
    cm: ControllerManager, clock: Clock
) -> None:
    # Both halves fall back to one whole-body damping. Handled one at a time, damping would
    # clash with the other half still active and the chain would drop to zero torque.
    add(cm, "zero", "bar/ZeroTorqueController")
    add(cm, "damping", "bar/DampingController", fallbacks=["zero"], damping_scalar=2.5)
    add(cm, "legs", "test/RaisingUpdate", joints=["j0", "j1"], fallbacks=["damping"])
    add(cm, "arms", "test/FailingUpdate", joints=["j2", "j3"], fallbacks=["damping"])
    assert cm.switch_controller(activate=["legs", "arms"]).ok
    JOURNAL.clear()

    events = step(cm, clock)

    assert [(e.failed, e.activated, e.deactivated) for e in events] == [
        ("legs", ("damping",), ()), ("arms", ("damping",), ()),
    ]
    assert cm.active_controllers() == ["damping"]
    # damping is one of bar's controllers, so the journal holds only the test controllers.
    hooks = [j for j in JOURNAL if j[1] != "update"]
    assert hooks == [("legs", "on_deactivate"), ("arms", "on_deactivate")]
    assert np.all(cm.table.commands[:, DAMPING] == 2.5)
    assert len(cm.fallback_events) == 2


def test_the_union_of_fallbacks_is_activated_once_in_first_asked_order(
    cm: ControllerManager, clock: Clock
) -> None:
    add(cm, "legs_safe", joints=["j0", "j1"], value=0.4)
    add(cm, "arms_safe", joints=["j2", "j3"], value=0.6)
    add(cm, "legs", "test/FailingUpdate", joints=["j0", "j1"],
        fallbacks=["legs_safe", "arms_safe"])
    add(cm, "arms", "test/FailingUpdate", joints=["j2", "j3"],
        fallbacks=["arms_safe", "legs_safe"])
    assert cm.switch_controller(activate=["legs", "arms"]).ok
    JOURNAL.clear()

    events = step(cm, clock)

    activations = [j for j in JOURNAL if j[1] == "on_activate"]
    assert activations == [("legs_safe", "on_activate"), ("arms_safe", "on_activate")]
    assert events[0].activated == ("legs_safe", "arms_safe")
    assert events[1].activated == ("legs_safe", "arms_safe")
    expected = np.clip(np.array([[0.4] * 5, [0.4] * 5, [0.6] * 5, [0.6] * 5]), *bounds())
    assert np.array_equal(cm.table.commands, expected)


def test_two_fallbacks_that_clash_the_later_hands_over_to_its_own(
    cm: ControllerManager, clock: Clock
) -> None:
    add(cm, "zero", "bar/ZeroTorqueController", joints=["j2", "j3"])
    add(cm, "whole_safe", value=0.4)
    add(cm, "arms_safe", joints=["j2", "j3"], value=0.6, fallbacks=["zero"])
    add(cm, "legs", "test/FailingUpdate", joints=["j0", "j1"], fallbacks=["whole_safe"])
    add(cm, "arms", "test/FailingUpdate", joints=["j2", "j3"], fallbacks=["arms_safe"])
    assert cm.switch_controller(activate=["legs", "arms"]).ok

    events = step(cm, clock)

    # whole_safe (asked first) wins; arms_safe's own fallback zero clashes with it too.
    assert cm.active_controllers() == ["whole_safe"]
    assert events[0].activated == ("whole_safe",)
    assert events[1].activated == ()
    assert np.array_equal(cm.table.commands, np.clip(np.full((4, 5), 0.4), *bounds()))


def test_an_unconfigured_fallback_in_the_chain_hands_over_to_its_own_fallbacks(
    robot: ControllerManager, clock: Clock
) -> None:
    # Only a primary's direct fallbacks must be configured to activate it; further down
    # the chain an unconfigured one is skipped for its own fallbacks.
    add(robot, "raw_fallback", configure=False, fallbacks=["damping"])
    add(robot, "bad_fallback", "test/FailingUpdate", fallbacks=["raw_fallback"])
    add(robot, "primary", "test/FailingUpdate", fallbacks=["bad_fallback"])
    start(robot, "primary")
    events = step(robot, clock)
    assert events[0].activated == ("damping",)
    assert robot.active_controllers() == ["jsb", "damping"]
    assert states_of(robot)["raw_fallback"] == "unconfigured"
    assert np.array_equal(robot.table.commands, damping_command())


def test_a_failed_controller_listed_as_another_failures_fallback_is_not_reactivated(
    cm: ControllerManager, clock: Clock
) -> None:
    add(cm, "legs_safe", joints=["j0", "j1"], value=0.4)
    add(cm, "legs", "test/FailingUpdate", joints=["j0", "j1"], fallbacks=["legs_safe"])
    add(cm, "arms", "test/FailingUpdate", joints=["j2", "j3"], fallbacks=["legs"])
    assert cm.switch_controller(activate=["legs", "arms"]).ok
    events = step(cm, clock)
    assert cm.active_controllers() == ["legs_safe"]
    assert events[1].activated == ()
