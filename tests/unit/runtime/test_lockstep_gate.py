"""PolicyStepGate: the runner process gets the first state of each policy step it may take."""

from __future__ import annotations

import numpy as np

from bar.msgs import Header, JointState
from bar.runtime.lockstep import PolicyStepGate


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
