"""ControllerManager.update: loans, unclaimed interfaces, the final clamp; and shutdown."""

from __future__ import annotations

import numpy as np
import pytest
from control_rig import LIMITS, PERIOD, Clock, add, bounds, step, zero_command_after_clamp
from failing_controllers import JOURNAL, RecordingController

from bar.control import (
    DAMPING,
    EFFORT,
    POSITION,
    STIFFNESS,
    VELOCITY,
    ControllerManager,
    LifecycleState,
    ReturnType,
    Strictness,
)


def within_limits(commands: np.ndarray) -> bool:
    lower, upper = bounds()
    return bool(np.all(np.isfinite(commands)) and np.all(commands >= lower)
                and np.all(commands <= upper))


# ------------------------------------------------------------------ unclaimed cells


def test_with_no_controller_active_every_command_is_zero_torque(
    cm: ControllerManager, clock: Clock
) -> None:
    cm.table.commands[:] = 3.0  # left over from anything
    step(cm, clock)
    assert np.array_equal(cm.table.commands, zero_command_after_clamp())
    assert np.all(cm.table.commands[:, VELOCITY:] == 0.0)


def test_unclaimed_command_interfaces_are_zero_every_cycle(
    cm: ControllerManager, clock: Clock
) -> None:
    add(cm, "pos", joints=["j0", "j1"], interfaces=["position", "stiffness"], value=0.5)
    assert cm.switch_controller(activate=["pos"]).ok
    for _ in range(3):
        cm.table.commands[:] = 9.0  # someone scribbles between cycles
        step(cm, clock)
        expected = zero_command_after_clamp()
        expected[[0, 1], POSITION] = 0.5
        expected[[0, 1], STIFFNESS] = 0.5
        assert np.array_equal(cm.table.commands, expected)


def test_deactivated_controllers_cells_return_to_zero(cm: ControllerManager, clock: Clock) -> None:
    add(cm, "a", value=0.5)
    assert cm.switch_controller(activate=["a"]).ok
    step(cm, clock)
    assert np.all(cm.table.commands[:, DAMPING] == 0.5)
    assert cm.switch_controller(deactivate=["a"]).ok
    assert np.all(cm.table.commands == 0.0), "zeroed at deactivation, before the next cycle"
    step(cm, clock)
    assert np.array_equal(cm.table.commands, zero_command_after_clamp())


# ------------------------------------------------------------------------ loans


def test_a_contiguous_full_claim_writes_straight_into_the_table(cm: ControllerManager) -> None:
    ctrl = add(cm, "mid", joints=["j1", "j2"])
    assert cm.switch_controller(activate=["mid"]).ok
    assert np.shares_memory(ctrl.command, cm.table.commands)
    assert np.shares_memory(ctrl.state, cm.table.states)


def test_a_non_contiguous_claim_is_pushed_to_the_right_rows(
    cm: ControllerManager, clock: Clock
) -> None:
    ctrl = add(cm, "ends", joints=["j3", "j0"], value=0.2)
    assert cm.switch_controller(activate=["ends"]).ok
    assert not np.shares_memory(ctrl.command, cm.table.commands)
    step(cm, clock)
    assert np.all(cm.table.commands[[0, 3], VELOCITY:] == 0.2)
    assert np.array_equal(cm.table.commands[[1, 2]], zero_command_after_clamp()[[1, 2]])


def test_a_partial_claim_cannot_write_interfaces_it_did_not_claim(
    cm: ControllerManager, clock: Clock
) -> None:
    add(cm, "kp", joints=["j0"], interfaces=["stiffness"], value=50.0)
    add(cm, "kd", joints=["j0"], interfaces=["damping"], value=3.0)
    assert cm.switch_controller(activate=["kp", "kd"]).ok
    kp = cm.controller("kp")
    assert isinstance(kp, RecordingController)
    kp.columns = list(range(5))  # a buggy controller writing its whole buffer
    step(cm, clock)
    assert cm.table.commands[0, STIFFNESS] == 50.0
    assert cm.table.commands[0, DAMPING] == 3.0, "kp overwrote kd's interface"
    assert cm.table.commands[0, EFFORT] == 0.0


def test_each_update_sees_the_state_measured_this_cycle(
    cm: ControllerManager, clock: Clock
) -> None:
    seen: list[np.ndarray] = []

    class Watcher(RecordingController):
        def update(self, time: float, period: float) -> ReturnType:
            seen.append(self.state.copy())
            return ReturnType.OK

    cm.registry.register("test/Watcher", Watcher)
    add(cm, "contiguous", "test/Watcher", joints=["j0", "j1"], interfaces=[])
    add(cm, "scattered", "test/Watcher", joints=["j3", "j1"], interfaces=[])
    assert cm.switch_controller(activate=["contiguous", "scattered"]).ok
    for k in range(3):
        cm.table.states[:] = np.arange(12.0).reshape(4, 3) + 100 * k
        step(cm, clock)
        assert np.array_equal(seen[-2], cm.table.states[[0, 1]])
        assert np.array_equal(seen[-1], cm.table.states[[3, 1]])


def test_update_receives_the_time_and_period(cm: ControllerManager) -> None:
    got: list[tuple[float, float]] = []

    class Timed(RecordingController):
        def update(self, time: float, period: float) -> ReturnType:
            got.append((time, period))
            return ReturnType.OK

    cm.registry.register("test/Timed", Timed)
    add(cm, "t", "test/Timed")
    assert cm.switch_controller(activate=["t"]).ok
    cm.update(1.25, PERIOD)
    assert got == [(1.25, PERIOD)]


def test_controllers_update_in_load_order(cm: ControllerManager, clock: Clock) -> None:
    add(cm, "first", joints=["j0"])
    add(cm, "second", joints=["j1"])
    assert cm.switch_controller(activate=["second", "first"]).ok
    JOURNAL.clear()
    step(cm, clock)
    assert JOURNAL == [("first", "update"), ("second", "update")]


# ------------------------------------------------------------- finite and limited


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "huge", "-huge"])
@pytest.mark.parametrize("interface", ["position", "velocity", "effort", "stiffness", "damping"])
@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_commands_after_update_are_finite_and_within_limits_whatever_a_controller_writes(
    cm: ControllerManager, clock: Clock, bad: str, interface: str
) -> None:
    add(cm, "garbage", "test/Garbage", value=0.1, bad=bad, bad_joints=["j1", "j2"],
        bad_interfaces=[interface])
    assert cm.switch_controller(activate=["garbage"]).ok
    step(cm, clock, 2)
    assert within_limits(cm.table.commands)
    # The untouched joints keep exactly what the controller wrote.
    assert np.array_equal(cm.table.commands[[0, 3]], np.full((2, 5), 0.1))


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_a_non_finite_command_zeroes_that_joint_and_is_reported(
    cm: ControllerManager, clock: Clock, bad: str
) -> None:
    add(cm, "garbage", "test/Garbage", value=0.1, bad=bad, bad_joints=["j2"],
        bad_interfaces=["effort"])
    assert cm.switch_controller(activate=["garbage"]).ok
    step(cm, clock)
    assert cm.commands_finite is False
    assert cm.limiter.last_nonfinite_joints == ("j2",)
    assert cm.limiter.nonfinite_events == 1
    assert np.array_equal(cm.table.commands[2], zero_command_after_clamp()[2])
    assert cm.controller("garbage").lifecycle_state is LifecycleState.ACTIVE


def test_huge_values_are_clamped_to_each_joints_own_limits(
    cm: ControllerManager, clock: Clock
) -> None:
    add(cm, "big", value=1e9)
    assert cm.switch_controller(activate=["big"]).ok
    step(cm, clock)
    assert np.array_equal(cm.table.commands, bounds()[1])
    assert cm.commands_finite is True
    assert cm.table.commands[2, STIFFNESS] == LIMITS[2].stiffness_max


def test_negative_huge_values_are_clamped_to_the_lower_bounds(
    cm: ControllerManager, clock: Clock
) -> None:
    add(cm, "big", value=-1e9)
    assert cm.switch_controller(activate=["big"]).ok
    step(cm, clock)
    assert np.array_equal(cm.table.commands, bounds()[0])


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_commands_stay_finite_and_limited_through_a_failing_controller(
    cm: ControllerManager, clock: Clock
) -> None:
    # FailingUpdate and RaisingUpdate write NaN / inf into their (view) loans before failing.
    add(cm, "zero", "bar/ZeroTorqueController")
    add(cm, "raising", "test/RaisingUpdate", fallbacks=["zero"], fail_after=2, value=1e9)
    assert cm.switch_controller(activate=["raising"]).ok
    for _ in range(5):
        step(cm, clock)
        assert within_limits(cm.table.commands)
    assert cm.active_controllers() == ["zero"]


def test_commands_stay_finite_without_any_fallback(cm: ControllerManager, clock: Clock) -> None:
    add(cm, "failing", "test/FailingUpdate", joints=["j0", "j1"])
    assert cm.switch_controller(activate=["failing"]).ok
    step(cm, clock)
    assert within_limits(cm.table.commands)
    assert cm.commands_finite is True, "the failed controller's NaN must be gone before the clamp"


# -------------------------------------------------------------------- shutdown


def test_shutdown_deactivates_cleans_up_and_finalizes_everything(
    cm: ControllerManager, clock: Clock
) -> None:
    add(cm, "jsb", "bar/JointStateBroadcaster")
    a = add(cm, "a", joints=["j0", "j1"], value=0.3)
    b = add(cm, "b", joints=["j2", "j3"], value=0.3)
    raw = add(cm, "raw", configure=False)
    assert cm.switch_controller(activate=["jsb", "a"]).ok
    step(cm, clock)

    cm.shutdown()

    assert all(info.state is LifecycleState.FINALIZED for info in cm.list_controllers())
    assert a.calls[-2:] == ["on_deactivate", "on_cleanup"]  # type: ignore[attr-defined]
    assert b.calls[-1] == "on_cleanup"  # type: ignore[attr-defined]
    assert "on_deactivate" not in b.calls  # type: ignore[attr-defined]
    assert raw.calls == []  # type: ignore[attr-defined]  never configured: nothing to undo
    assert cm.active_controllers() == []
    assert np.all(cm.table.commands[[0, 1]] == 0.0), "a's cells are released as zero"
    assert np.all(cm.table.commands[:, VELOCITY:] == 0.0), "no torque anywhere"


def test_shutdown_deactivates_before_any_cleanup(cm: ControllerManager) -> None:
    add(cm, "a", joints=["j0"])
    add(cm, "b", joints=["j1"])
    assert cm.switch_controller(activate=["a", "b"]).ok
    JOURNAL.clear()
    cm.shutdown()
    hooks = [hook for _, hook in JOURNAL]
    assert hooks == ["on_deactivate", "on_deactivate", "on_cleanup", "on_cleanup"]


def test_shutdown_survives_a_raising_on_deactivate(cm: ControllerManager) -> None:
    add(cm, "sticky", "test/RaisingDeactivate")
    assert cm.switch_controller(activate=["sticky"]).ok
    cm.shutdown()
    assert cm.controller("sticky").lifecycle_state is LifecycleState.FINALIZED


@pytest.mark.parametrize("strictness", list(Strictness))
def test_finalized_controllers_cannot_be_activated(
    cm: ControllerManager, strictness: Strictness
) -> None:
    add(cm, "a")
    cm.shutdown()
    result = cm.switch_controller(activate=["a"], strictness=strictness)
    assert not result.ok
    assert result.errors == ("cannot activate a: it is finalized, not configured",)


def test_update_after_shutdown_writes_zero_torque(cm: ControllerManager, clock: Clock) -> None:
    add(cm, "a", value=0.5)
    assert cm.switch_controller(activate=["a"]).ok
    cm.shutdown()
    step(cm, clock)
    assert np.array_equal(cm.table.commands, zero_command_after_clamp())
