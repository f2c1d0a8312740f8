"""Per-controller update_rate: a controller runs every k-th manager cycle (ros2_control)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_rig import PERIOD, Clock, add, step
from failing_controllers import RecordingController
from pydantic import BaseModel

from bar.control import (
    STIFFNESS,
    ControllerContext,
    ControllerLoadError,
    ControllerManager,
    ReturnType,
)


class Timed(RecordingController):
    """Records (time, period) of every update and writes its update count as stiffness."""

    def __init__(self, params: BaseModel, context: ControllerContext) -> None:
        super().__init__(params, context)
        self.seen: list[tuple[float, float]] = []

    def update(self, time: float, period: float) -> ReturnType:
        self.seen.append((time, period))
        self.updates += 1
        self.command[:, STIFFNESS] = float(self.updates)
        return ReturnType.OK


class FailingTimed(Timed):
    """Fails on its first update."""

    def update(self, time: float, period: float) -> ReturnType:
        super().update(time, period)
        return ReturnType.ERROR


@pytest.fixture
def timed(cm: ControllerManager) -> ControllerManager:
    cm.registry.register("test/Timed", Timed)
    cm.registry.register("test/FailingTimed", FailingTimed)
    return cm


def cycles_run(ctrl: Timed) -> list[int]:
    """Which manager cycles (by time) the controller ran in."""
    return [round(t / PERIOD) for t, _ in ctrl.seen]


def test_a_controller_at_a_divisor_rate_runs_every_kth_cycle_with_its_own_period(
    timed: ControllerManager, clock: Clock
) -> None:
    ctrl = add(timed, "slow", "test/Timed", update_rate=125)  # 500 / 125 = every 4th
    assert isinstance(ctrl, Timed)
    assert ctrl.context.update_rate == 125.0, "a controller is told its own rate"
    assert timed.switch_controller(activate=["slow"]).ok
    step(timed, clock, 12)
    assert cycles_run(ctrl) == [0, 4, 8]
    assert all(math.isclose(p, 4 * PERIOD) for _, p in ctrl.seen)


@pytest.mark.parametrize("rate", [0, 500])
def test_rate_zero_or_the_managers_runs_every_cycle(
    timed: ControllerManager, clock: Clock, rate: float
) -> None:
    ctrl = add(timed, "fast", "test/Timed", update_rate=rate)
    assert timed.switch_controller(activate=["fast"]).ok
    step(timed, clock, 3)
    assert cycles_run(ctrl) == [0, 1, 2]  # type: ignore[arg-type]
    assert ctrl.context.update_rate == 500.0
    assert timed.list_controllers()[0].update_rate == 500.0


def test_a_slow_controller_starts_on_the_first_cycle_after_its_activation(
    timed: ControllerManager, clock: Clock
) -> None:
    ctrl = add(timed, "slow", "test/Timed", update_rate=250)
    step(timed, clock, 3)
    assert timed.switch_controller(activate=["slow"]).ok
    step(timed, clock, 5)
    assert cycles_run(ctrl) == [3, 5, 7]  # type: ignore[arg-type]


def test_between_its_runs_a_slow_controllers_commands_stay(
    timed: ControllerManager, clock: Clock
) -> None:
    add(timed, "slow", "test/Timed", joints=["j3", "j0"], update_rate=250)  # a copied loan
    assert timed.switch_controller(activate=["slow"]).ok
    seen = []
    for _ in range(4):
        step(timed, clock)
        seen.append(float(timed.table.commands[0, STIFFNESS]))
    assert seen == [1.0, 1.0, 2.0, 2.0], "held, not zeroed, in the cycles it skips"


def test_controllers_of_different_rates_run_side_by_side(
    timed: ControllerManager, clock: Clock
) -> None:
    fast = add(timed, "fast", "test/Timed", joints=["j0", "j1"])
    slow = add(timed, "slow", "test/Timed", joints=["j2", "j3"], update_rate=100)
    assert timed.switch_controller(activate=["fast", "slow"]).ok
    step(timed, clock, 10)
    assert cycles_run(fast) == list(range(10))  # type: ignore[arg-type]
    assert cycles_run(slow) == [0, 5]  # type: ignore[arg-type]
    assert np.all(timed.table.commands[:2, STIFFNESS] == 10.0)
    assert np.all(timed.table.commands[2:, STIFFNESS] == 2.0)


def test_a_slow_fallback_runs_in_the_failing_cycle_then_at_its_own_rate(
    timed: ControllerManager, clock: Clock
) -> None:
    fallback = add(timed, "safe", "test/Timed", update_rate=250)
    primary = add(timed, "primary", "test/FailingTimed", fallbacks=["safe"])
    step(timed, clock)
    assert timed.switch_controller(activate=["primary"]).ok
    events = step(timed, clock, 5)
    assert [e.failed for e in events] == ["primary"]
    assert cycles_run(primary) == [1]  # type: ignore[arg-type]
    assert cycles_run(fallback) == [1, 3, 5]  # type: ignore[arg-type]
    assert all(math.isclose(p, 2 * PERIOD) for _, p in fallback.seen)  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    ("rate", "message"),
    [
        (300, "update_rate 300 Hz does not divide controller_manager.update_rate 500 Hz"),
        (1000, "update_rate 1000 Hz is above controller_manager.update_rate 500 Hz"),
        (-1, "update_rate -1.0 Hz: must be a finite number of Hz, 0 or more"),
        (float("nan"), "update_rate nan Hz: must be a finite number of Hz, 0 or more"),
        (float("inf"), "update_rate inf Hz: must be a finite number of Hz, 0 or more"),
    ],
)
def test_load_refuses_a_rate_that_does_not_divide_the_managers(
    timed: ControllerManager, rate: float, message: str
) -> None:
    with pytest.raises(ControllerLoadError) as info:
        add(timed, "odd", "test/Timed", update_rate=rate)
    assert str(info.value).startswith(f"odd: {message}")
    assert timed.list_controllers() == []


def test_the_error_suggests_the_nearest_rates_that_divide(timed: ControllerManager) -> None:
    with pytest.raises(ControllerLoadError, match=r"e\.g\. 500 or 250 Hz"):
        add(timed, "odd", "test/Timed", update_rate=300)
