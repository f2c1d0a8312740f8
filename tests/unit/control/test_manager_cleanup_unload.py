"""ControllerManager.cleanup_controller and unload_controller (ros2_control's
test_cleanup_controller.cpp and test_load_controller.cpp cases, plus bar's fallback guard)."""

from __future__ import annotations

import numpy as np
import pytest
from control_rig import Clock, add, states_of, step

from bar.control import ControllerManager, LifecycleState, ReturnType

# ------------------------------------------------------------------------ cleanup


def test_cleanup_of_an_inactive_controller_runs_on_cleanup_and_unconfigures_it(
    cm: ControllerManager,
) -> None:
    ctrl = add(cm, "rec")
    assert cm.cleanup_controller("rec") is ReturnType.OK
    assert ctrl.lifecycle_state is LifecycleState.UNCONFIGURED
    assert ctrl.calls == ["on_configure", "on_cleanup"]  # type: ignore[attr-defined]
    result = cm.switch_controller(activate=["rec"])
    assert not result.ok and "unconfigured" in result.message
    assert cm.configure_controller("rec") is ReturnType.OK
    assert cm.switch_controller(activate=["rec"]).ok


def test_cleanup_of_an_unconfigured_controller_does_nothing_and_is_ok(
    cm: ControllerManager,
) -> None:
    ctrl = add(cm, "raw", configure=False)
    assert cm.cleanup_controller("raw") is ReturnType.OK
    assert ctrl.calls == []  # type: ignore[attr-defined]
    assert ctrl.lifecycle_state is LifecycleState.UNCONFIGURED


def test_cleanup_of_an_active_controller_is_refused(cm: ControllerManager, clock: Clock) -> None:
    ctrl = add(cm, "rec", value=0.3)
    assert cm.switch_controller(activate=["rec"]).ok
    assert cm.cleanup_controller("rec") is ReturnType.ERROR
    assert ctrl.lifecycle_state is LifecycleState.ACTIVE
    assert "on_cleanup" not in ctrl.calls  # type: ignore[attr-defined]
    step(cm, clock)
    assert np.all(cm.table.commands[:, 1:] == 0.3), "it still runs"


def test_cleanup_of_the_fallback_of_an_active_controller_is_refused(
    cm: ControllerManager,
) -> None:
    damping = add(cm, "damping", "bar/DampingController")
    add(cm, "primary", fallbacks=["damping"])
    assert cm.switch_controller(activate=["primary"]).ok
    assert cm.cleanup_controller("damping") is ReturnType.ERROR
    assert damping.lifecycle_state is LifecycleState.INACTIVE
    assert cm.switch_controller(deactivate=["primary"]).ok
    assert cm.cleanup_controller("damping") is ReturnType.OK


def test_a_failing_on_cleanup_leaves_the_controller_inactive(cm: ControllerManager) -> None:
    ctrl = add(cm, "sticky", "test/FailedCleanup")
    assert cm.cleanup_controller("sticky") is ReturnType.ERROR
    assert ctrl.lifecycle_state is LifecycleState.INACTIVE


@pytest.mark.parametrize("call", ["cleanup_controller", "unload_controller"])
def test_cleanup_and_unload_of_an_unknown_controller_are_errors(
    cm: ControllerManager, call: str
) -> None:
    assert getattr(cm, call)("ghost") is ReturnType.ERROR


def test_cleanup_of_a_finalized_controller_is_refused(cm: ControllerManager) -> None:
    add(cm, "rec")
    cm.shutdown()
    assert cm.cleanup_controller("rec") is ReturnType.ERROR


# ------------------------------------------------------------------------- unload


def test_unload_of_an_inactive_controller_cleans_it_up_and_forgets_it(
    cm: ControllerManager,
) -> None:
    ctrl = add(cm, "rec")
    assert cm.unload_controller("rec") is ReturnType.OK
    assert ctrl.calls == ["on_configure", "on_cleanup"]  # type: ignore[attr-defined]
    assert ctrl.lifecycle_state is LifecycleState.FINALIZED
    assert cm.list_controllers() == []
    with pytest.raises(KeyError):
        cm.controller("rec")
    assert not cm.switch_controller(activate=["rec"]).ok


def test_unload_of_an_unconfigured_controller_calls_no_hook(cm: ControllerManager) -> None:
    ctrl = add(cm, "raw", configure=False)
    assert cm.unload_controller("raw") is ReturnType.OK
    assert ctrl.calls == []  # type: ignore[attr-defined]
    assert states_of(cm) == {}


def test_unload_of_an_active_controller_is_refused(cm: ControllerManager, clock: Clock) -> None:
    ctrl = add(cm, "rec", value=0.3)
    assert cm.switch_controller(activate=["rec"]).ok
    assert cm.unload_controller("rec") is ReturnType.ERROR
    assert ctrl.lifecycle_state is LifecycleState.ACTIVE
    assert cm.active_controllers() == ["rec"]
    step(cm, clock)
    assert np.all(cm.table.commands[:, 1:] == 0.3)


def test_unload_of_the_fallback_of_an_active_controller_is_refused(
    cm: ControllerManager, clock: Clock
) -> None:
    add(cm, "damping", "bar/DampingController")
    add(cm, "primary", "test/FailingUpdate", fallbacks=["damping"], fail_after=1)
    assert cm.switch_controller(activate=["primary"]).ok
    assert cm.unload_controller("damping") is ReturnType.ERROR
    assert "damping" in states_of(cm)
    step(cm, clock, 2)
    assert cm.active_controllers() == ["damping"], "the fallback was still there when needed"


def test_unload_goes_on_when_on_cleanup_fails(cm: ControllerManager) -> None:
    # As ros2_control: a failed clean-up is logged; the controller holds nothing and goes.
    add(cm, "sticky", "test/FailedCleanup")
    assert cm.unload_controller("sticky") is ReturnType.OK
    assert states_of(cm) == {}


def test_a_name_can_be_loaded_again_after_unload_and_claims_stay_exact(
    cm: ControllerManager, clock: Clock
) -> None:
    add(cm, "first", joints=["j0", "j1"], value=0.2)
    add(cm, "second", joints=["j2", "j3"], value=0.4)
    assert cm.unload_controller("first") is ReturnType.OK
    add(cm, "first", joints=["j0", "j1"], value=0.6)
    assert cm.switch_controller(activate=["first", "second"]).ok
    step(cm, clock)
    assert np.all(cm.table.commands[:2, 1:] == 0.6)
    assert np.all(cm.table.commands[2:, 1:] == 0.4)
    assert cm.switch_controller(deactivate=["second"]).ok
    step(cm, clock)
    assert np.all(cm.table.commands[:2, 1:] == 0.6), "deactivating second freed only its cells"
    assert np.all(cm.table.commands[2:, 1:] == 0.0)
