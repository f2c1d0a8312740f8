"""The policy-step grid rule the runner and bar sim's lockstep share."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from bar.policy.checks import policy_step


def test_a_stamp_a_hair_below_a_multiple_counts_as_on_it() -> None:
    assert 0.3 / 0.1 < 3  # what floor alone would get wrong
    assert policy_step(0.3, 0.1) == 3
    assert policy_step(0.0, 0.02) == 0
    assert policy_step(0.0199, 0.02) == 0
    assert policy_step(0.02, 0.02) == 1


@settings(max_examples=50, deadline=None)
@given(ticks_per_step=st.integers(1, 50), rate=st.sampled_from([50.0, 200.0, 500.0, 1000.0]),
       start=st.integers(0, 100_000))
def test_on_control_ticks_a_new_step_starts_every_ticks_per_step_ticks(
    ticks_per_step: int, rate: float, start: int
) -> None:
    dt = 1.0 / rate
    policy_dt = ticks_per_step / rate
    new_steps = [k for k in range(start, start + 3 * ticks_per_step + 1)
                 if policy_step(k * dt, policy_dt) != policy_step((k - 1) * dt, policy_dt)]
    assert new_steps == [k for k in range(start, start + 3 * ticks_per_step + 1)
                         if k % ticks_per_step == 0]
