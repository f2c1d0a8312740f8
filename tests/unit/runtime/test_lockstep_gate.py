"""The lockstep's gates: the runner process gets the first state of each policy step it may
take (PolicyStepGate), and telemetry when it changes, at its steps and on a heartbeat
(ChangeGate)."""

from __future__ import annotations

import numpy as np

from bar.msgs import (
    ControlMode,
    Fault,
    FaultKind,
    Header,
    JointState,
    SafetyStatus,
    StandbyState,
    Twist,
)
from bar.runtime.lockstep import ChangeGate, PolicyStepGate, content_of


def state(stamp: float) -> JointState:
    return JointState(Header(stamp), ["a"], np.zeros(1), np.zeros(1), np.zeros(1))


def test_only_the_first_state_of_each_policy_step_passes() -> None:
    gate = PolicyStepGate(0.02)
    passed = [round(0.002 * k, 6) for k in range(25) if gate(state(0.002 * k))]
    assert passed == [0.0, 0.02, 0.04]


def test_a_state_in_the_middle_of_a_step_never_passes_as_its_first() -> None:
    engaged = [False]
    gate = PolicyStepGate(0.02, lambda: engaged[0])
    assert not gate(state(0.02))  # closed: held back, the step counted as seen
    assert gate.held is not None and gate.held.header.stamp == 0.02
    engaged[0] = True
    assert not gate(state(0.022))  # still step 1: the runner would not step here either
    assert gate(state(0.04))
    assert gate.held is None


def test_a_held_message_is_taken_once_and_only_for_its_stamp() -> None:
    gate = PolicyStepGate(0.02, lambda: False)
    gate(state(0.02))
    assert gate.take_held(0.04) is None
    assert gate.take_held(0.02).header.stamp == 0.02
    assert gate.take_held(0.02) is None


def test_on_pass_sees_each_message_let_through_before_it_goes_out() -> None:
    seen: list[float] = []
    gate = PolicyStepGate(0.02, on_pass=lambda m: seen.append(m.header.stamp))
    for k in range(12):
        gate(state(0.002 * k))
    assert seen == [0.0, 0.02]


# ----------------------------------------------------------------------------- ChangeGate
def mode(stamp: float, controller: str = "", state_name: str = "standby",
         in_state: float = 0.0) -> ControlMode:
    return ControlMode(Header(stamp), state_name, controller, in_state)


def passed_at(gate: ChangeGate, messages: list[ControlMode]) -> list[float]:
    return [round(m.header.stamp, 6) for m in messages if gate(m)]


def mode_manager_ticks(start: float, stop: float) -> list[ControlMode]:
    """/control_mode at the mode manager's 50 Hz, time_in_state counting (not content)."""
    n = round((stop - start) / 0.02)
    return [mode(start + 0.02 * k, in_state=0.02 * k) for k in range(n)]


def test_unchanged_telemetry_is_held_back_outside_the_runners_steps() -> None:
    gate = ChangeGate(0.02, content_of(ControlMode), lambda: False, heartbeat_s=0.5)
    out = passed_at(gate, mode_manager_ticks(0.0, 2.0))
    assert out == [0.0, 0.5, 1.0, 1.5]  # the first, then one heartbeat every 0.5 s
    assert (gate.passed, gate.held_back) == (4, 96)


def test_a_change_goes_out_at_once_even_closed_and_mid_step() -> None:
    gate = ChangeGate(0.02, content_of(ControlMode), lambda: False, heartbeat_s=0.5)
    assert gate(mode(0.100))
    assert not gate(mode(0.120, in_state=0.02))  # same content: held back
    assert gate(mode(0.122, "remote_policy_controller", "remote"))  # transition, mid-step
    assert not gate(mode(0.124, "remote_policy_controller", "remote", 0.002))
    assert gate(mode(0.126, "", "standby", 0.0))  # and back: a change again
    refused = mode(0.128)
    refused.last_refused_intent, refused.last_refusal_reason = "load", "not from damping"
    assert gate(refused)  # a refusal is content too


def test_while_open_the_first_message_of_each_policy_step_goes_out() -> None:
    engaged = [False]
    gate = ChangeGate(0.02, content_of(ControlMode), lambda: engaged[0], heartbeat_s=0.5)
    assert passed_at(gate, mode_manager_ticks(0.0, 0.1)) == [0.0]
    engaged[0] = True  # the runner may step: one per step, as the mode manager ticks
    ticks = mode_manager_ticks(0.1, 0.2)
    assert passed_at(gate, ticks) == [round(m.header.stamp, 6) for m in ticks]
    # Two messages in one step (a transition and the tick's own): the second is held back.
    assert gate(mode(0.2))
    assert not gate(mode(0.2, in_state=0.001))
    engaged[0] = False
    assert passed_at(gate, mode_manager_ticks(0.22, 0.4)) == []


def test_a_velocity_command_goes_out_when_it_changes() -> None:
    gate = ChangeGate(0.02, content_of(Twist), lambda: False, heartbeat_s=0.5)

    def twist(stamp: float, vx: float, wz: float = 0.0) -> Twist:
        return Twist(Header(stamp), np.array([vx, 0.0, 0.0]), np.array([0.0, 0.0, wz]))

    sent = [gate(twist(0.02 * k, 0.0)) for k in range(10)]
    assert sent == [True] + [False] * 9
    assert gate(twist(0.2, 0.3))
    assert not gate(twist(0.22, 0.3))
    assert gate(twist(0.24, 0.3, 0.1))  # the angular part counts too
    assert gate(twist(0.26, 0.0))


def test_stamps_going_back_let_a_message_out() -> None:
    gate = ChangeGate(0.02, content_of(ControlMode), lambda: False, heartbeat_s=0.5)
    assert gate(mode(3.0))
    assert not gate(mode(3.02))
    assert gate(mode(0.0))  # the stack restarted: its first message goes out


def test_safety_and_standby_state_pass_on_what_they_say_not_on_their_numbers() -> None:
    safety = ChangeGate(0.02, content_of(SafetyStatus), lambda: False, heartbeat_s=0.5)
    fault = Fault(FaultKind.POSITION_LIMIT, "knee", 1.0, 0.9)
    assert safety(SafetyStatus(Header(0.0)))
    assert not safety(SafetyStatus(Header(0.1)))
    assert safety(SafetyStatus(Header(0.2), False, [fault], "knee"))
    worse = Fault(FaultKind.POSITION_LIMIT, "knee", 1.1, 0.9)
    assert not safety(SafetyStatus(Header(0.3), False, [worse], "knee"))  # same fault
    standby = ChangeGate(0.02, content_of(StandbyState), lambda: False, heartbeat_s=0.5)
    assert standby(StandbyState(Header(0.0), False, 0, 0.0))
    assert not standby(StandbyState(Header(0.02), False, 0, 0.1))
    assert standby(StandbyState(Header(0.04), False, 1, 0.5))
    assert standby(StandbyState(Header(0.06), True, 1, 1.0))
