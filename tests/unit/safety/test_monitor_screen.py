"""The monitor's fast screen passes exactly the states in which it would find no fault."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bar.control import JointLimits
from bar.hardware.base import HardwareState
from bar.safety import SafetyMonitor, SafetySpec
from bar.transport import Bus

LIMITS = [
    JointLimits("hip", -1.0, 1.0, 10.0, 50.0, 100.0, 5.0),
    JointLimits("knee", 0.0, 2.0, 20.0, 80.0, 100.0, 5.0),
]
SPEC = SafetySpec(position_margin=0.1)
TIMEOUT = SPEC.state_timeout_ms / 1000.0


def near(bound: float) -> st.SearchStrategy[float]:
    """Values at a bound, one ulp either side of it, far inside, far out, NaN and ±inf."""
    return st.sampled_from([
        bound, math.nextafter(bound, math.inf), math.nextafter(bound, -math.inf),
        0.5 * bound, 2.0 * bound + 1.0, math.nan, math.inf, -math.inf,
    ])


def joint_values(i: int) -> st.SearchStrategy[tuple[float, float, float, float]]:
    lim = LIMITS[i]
    return st.tuples(
        st.one_of(near(lim.position_min - SPEC.position_margin),
                  near(lim.position_max + SPEC.position_margin)),
        st.one_of(near(lim.velocity_max * SPEC.velocity_factor),
                  near(-lim.velocity_max * SPEC.velocity_factor)),
        st.one_of(near(lim.effort_max * SPEC.effort_factor),
                  near(-lim.effort_max * SPEC.effort_factor)),
        near(TIMEOUT),
    )


@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")  # inf + -inf on purpose
@settings(max_examples=400, deadline=None)
@given(st.tuples(joint_values(0), joint_values(1)), st.booleans())
def test_the_screen_passes_a_state_exactly_when_classify_finds_no_fault(
    joints: tuple[tuple[float, float, float, float], ...], stacked: bool
) -> None:
    monitor = SafetyMonitor(SPEC, LIMITS, Bus())
    state = HardwareState.zeros(len(LIMITS))
    if not stacked:  # a backend without a stacked buffer: separate arrays
        state.stacked = None
        state.position, state.velocity, state.effort = (np.zeros(2) for _ in range(3))
    now = 10.0
    for i, (q, dq, tau, age) in enumerate(joints):
        state.position[i], state.velocity[i], state.effort[i] = q, dq, tau
        state.last_update[i] = now - age
    passed = monitor._screen(now, state)
    faults = monitor._classify(now, state, True)
    # A NaN time is no fault (classify is the judge) but the screen sends it to classify;
    # an age of ±inf (a last update at ∓inf) is judged the same by both.
    if all(not math.isnan(now - age) for *_, age in joints):
        assert passed == (not faults), (joints, faults)
    else:
        assert not passed
    assert monitor.check(now, state).ok == (not faults)
