"""CommandLimiter: the last gate before hardware."""

from __future__ import annotations

import numpy as np
import pytest
from control_rig import JOINTS, LIMITS, N, bounds

from bar.control import COMMAND_INTERFACES, CommandLimiter


@pytest.fixture
def limiter() -> CommandLimiter:
    return CommandLimiter(LIMITS)


def inside() -> np.ndarray:
    """A command strictly inside every bound."""
    lower, upper = bounds()
    return (lower + upper) / 2.0


def test_bounds_are_built_from_the_joint_limits(limiter: CommandLimiter) -> None:
    lower, upper = bounds()
    assert np.array_equal(limiter.lower, lower)
    assert np.array_equal(limiter.upper, upper)
    assert limiter.joint_names == JOINTS


def test_commands_inside_the_limits_pass_unchanged(limiter: CommandLimiter) -> None:
    commands = inside()
    expected = commands.copy()
    assert limiter.apply(commands) is True
    assert np.array_equal(commands, expected)
    assert limiter.nonfinite_events == 0


@pytest.mark.parametrize("column", range(5), ids=COMMAND_INTERFACES)
def test_each_column_is_clamped_to_its_own_bounds(limiter: CommandLimiter, column: int) -> None:
    lower, upper = bounds()
    high = inside()
    high[:, column] = 1e6
    assert limiter.apply(high) is True
    assert np.array_equal(high[:, column], upper[:, column])

    low = inside()
    low[:, column] = -1e6
    limiter.apply(low)
    assert np.array_equal(low[:, column], lower[:, column])

    others = [c for c in range(5) if c != column]
    assert np.array_equal(low[:, others], inside()[:, others])


def test_negative_gains_are_clamped_to_zero(limiter: CommandLimiter) -> None:
    commands = inside()
    commands[:, 3:] = -5.0
    limiter.apply(commands)
    assert np.all(commands[:, 3:] == 0.0)


def test_clamp_happens_in_place(limiter: CommandLimiter) -> None:
    commands = np.full((N, 5), 1e6)
    alias = commands
    limiter.apply(commands)
    assert alias is commands
    assert np.array_equal(commands, bounds()[1])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_row_is_zeroed_counted_and_reported(
    limiter: CommandLimiter, bad: float
) -> None:
    commands = inside()
    commands[1, 2] = bad
    good_rows = commands[[0, 2, 3]].copy()

    assert limiter.apply(commands) is False

    lower, upper = bounds()
    assert np.array_equal(commands[1], np.clip(np.zeros(5), lower[1], upper[1]))
    assert np.array_equal(commands[[0, 2, 3]], good_rows), "finite rows must be kept"
    assert limiter.nonfinite_events == 1
    assert limiter.last_nonfinite_joints == ("j1",)


def test_a_zeroed_row_is_still_clamped_into_the_position_range(limiter: CommandLimiter) -> None:
    commands = inside()
    commands[2, 0] = np.nan  # j2's position range is [0.25, 3.0]: 0 is outside it
    limiter.apply(commands)
    assert commands[2].tolist() == [0.25, 0.0, 0.0, 0.0, 0.0]


def test_several_bad_rows_in_one_cycle_count_as_one_event(limiter: CommandLimiter) -> None:
    commands = inside()
    commands[0, 4] = np.nan
    commands[3, 0] = np.inf
    limiter.apply(commands)
    assert limiter.nonfinite_events == 1
    assert limiter.last_nonfinite_joints == ("j0", "j3")
    assert np.all(np.isfinite(commands))


def test_events_accumulate_over_cycles_and_clean_cycles_return_true(
    limiter: CommandLimiter,
) -> None:
    for _ in range(3):
        commands = inside()
        commands[0, 0] = np.nan
        assert limiter.apply(commands) is False
    assert limiter.apply(inside()) is True
    assert limiter.nonfinite_events == 3
    assert limiter.last_nonfinite_joints == ("j0",)


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_huge_finite_values_whose_sum_overflows_are_clamped_not_zeroed(
    limiter: CommandLimiter,
) -> None:
    commands = np.full((N, 5), 1e308)  # finite, but the sum is inf
    assert limiter.apply(commands) is True
    assert np.array_equal(commands, bounds()[1])
    assert limiter.nonfinite_events == 0


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_opposite_infinities_are_caught_even_though_they_sum_to_nan(
    limiter: CommandLimiter,
) -> None:
    commands = inside()
    commands[0, 0] = np.inf
    commands[1, 0] = -np.inf
    assert limiter.apply(commands) is False
    assert limiter.last_nonfinite_joints == ("j0", "j1")
    assert np.all(np.isfinite(commands))
