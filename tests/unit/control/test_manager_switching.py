"""ControllerManager.switch_controller under STRICT and BEST_EFFORT."""

from __future__ import annotations

import numpy as np
import pytest
from control_rig import Clock, add, states_of, step
from failing_controllers import JOURNAL, RecordingController

from bar.control import ControllerManager, LifecycleState, ReturnType, Strictness, SwitchResult

BOTH = pytest.mark.parametrize("strictness", list(Strictness), ids=lambda s: s.value)


@pytest.fixture
def modes(cm: ControllerManager) -> ControllerManager:
    """Two mode controllers holding every interface, a broadcaster, zero torque active."""
    add(cm, "jsb", "bar/JointStateBroadcaster")
    add(cm, "zero", "bar/ZeroTorqueController")
    add(cm, "a", value=0.1)
    add(cm, "b", value=0.2)
    assert cm.switch_controller(activate=["jsb", "zero"]).ok
    JOURNAL.clear()
    return cm


def test_switch_deactivates_and_activates_and_says_so(modes: ControllerManager) -> None:
    result = modes.switch_controller(activate=["a"], deactivate=["zero"])
    assert result == SwitchResult(True, activated=("a",), deactivated=("zero",), errors=())
    assert bool(result) is True
    assert result.message == "switched: deactivated zero; activated a"
    assert states_of(modes) == {"jsb": "active", "zero": "inactive", "a": "active",
                                "b": "inactive"}


def test_empty_request_succeeds_and_changes_nothing(modes: ControllerManager) -> None:
    result = modes.switch_controller()
    assert result.ok
    assert result.message == "switched: nothing to do"
    assert modes.active_controllers() == ["jsb", "zero"]


def test_deactivate_runs_before_activate(
    cm: ControllerManager,
) -> None:
    add(cm, "a")
    add(cm, "b")
    assert cm.switch_controller(activate=["a"]).ok
    JOURNAL.clear()
    assert cm.switch_controller(deactivate=["a"], activate=["b"]).ok
    assert JOURNAL == [("a", "on_deactivate"), ("b", "on_activate")]


def test_activation_hands_the_controller_the_measured_state(
    modes: ControllerManager,
) -> None:
    modes.table.states[:] = np.arange(12.0).reshape(4, 3)
    assert modes.switch_controller(activate=["a"], deactivate=["zero"]).ok
    ctrl = modes.controller("a")
    assert isinstance(ctrl, RecordingController)
    assert ctrl.state_seen_at_activate is not None
    assert np.array_equal(ctrl.state_seen_at_activate, np.arange(12.0).reshape(4, 3))


def test_restart_deactivates_then_reactivates_the_same_controller(
    modes: ControllerManager,
) -> None:
    assert modes.switch_controller(activate=["a"], deactivate=["zero"]).ok
    JOURNAL.clear()
    result = modes.switch_controller(activate=["a"], deactivate=["a"])
    assert result.ok
    assert JOURNAL == [("a", "on_deactivate"), ("a", "on_activate")]
    assert modes.controller("a").lifecycle_state is LifecycleState.ACTIVE


# ----------------------------------------------------------------------- STRICT


def test_strict_unknown_name_fails_the_whole_request_and_changes_nothing(
    modes: ControllerManager,
) -> None:
    result = modes.switch_controller(activate=["a", "ghost"], deactivate=["zero"])
    assert not result.ok
    assert result.errors == ("cannot activate 'ghost': no such controller",)
    assert result.activated == () and result.deactivated == ()
    assert "switch refused" in result.message and "ghost" in result.message
    assert modes.active_controllers() == ["jsb", "zero"]
    assert JOURNAL == []


def test_strict_deactivating_an_unknown_name_fails(modes: ControllerManager) -> None:
    result = modes.switch_controller(deactivate=["ghost"])
    assert not result.ok
    assert result.errors == ("cannot deactivate 'ghost': no such controller",)


def test_strict_unconfigured_controller_fails_naming_its_state(cm: ControllerManager) -> None:
    add(cm, "raw", configure=False)
    result = cm.switch_controller(activate=["raw"])
    assert not result.ok
    assert result.errors == ("cannot activate raw: it is unconfigured, not configured",)
    assert cm.controller("raw").lifecycle_state is LifecycleState.UNCONFIGURED


def test_strict_activating_an_active_controller_fails(modes: ControllerManager) -> None:
    result = modes.switch_controller(activate=["zero"])
    assert not result.ok
    assert result.errors == ("cannot activate zero: it is already active",)
    assert modes.active_controllers() == ["jsb", "zero"]


def test_strict_deactivating_an_inactive_controller_fails(modes: ControllerManager) -> None:
    result = modes.switch_controller(activate=["a"], deactivate=["zero", "b"])
    assert not result.ok
    assert result.errors == ("cannot deactivate b: it is not active",)
    assert modes.active_controllers() == ["jsb", "zero"]


def test_strict_reports_every_problem_not_just_the_first(modes: ControllerManager) -> None:
    result = modes.switch_controller(activate=["ghost", "zero"], deactivate=["b"])
    assert not result.ok
    assert set(result.errors) == {
        "cannot deactivate b: it is not active",
        "cannot activate 'ghost': no such controller",
        "cannot activate zero: it is already active",
    }


# ------------------------------------------------------------------ BEST_EFFORT


def test_best_effort_drops_unknown_names_to_deactivate_and_does_the_rest(
    modes: ControllerManager,
) -> None:
    result = modes.switch_controller(
        activate=["a"], deactivate=["zero", "phantom"], strictness=Strictness.BEST_EFFORT,
    )
    assert not result.ok  # something was dropped
    assert result.activated == ("a",)
    assert result.deactivated == ("zero",)
    assert result.errors == ("cannot deactivate 'phantom': no such controller",)
    assert modes.active_controllers() == ["jsb", "a"]


@pytest.mark.parametrize(
    "activate", [["ghost"], ["ghost", "a"], ["a", "ghost"]], ids=["alone", "first", "last"]
)
def test_best_effort_unknown_name_to_activate_fails_and_changes_nothing(
    modes: ControllerManager, activate: list[str]
) -> None:
    # ros2_control: BEST_EFFORT deactivate [a] + activate [unknown] is an ERROR and a stays
    # active. bar refuses whatever the order of the names: a typo must not leave only the
    # deactivation done.
    result = modes.switch_controller(
        activate=activate, deactivate=["zero"], strictness=Strictness.BEST_EFFORT
    )
    assert not result.ok
    assert "cannot activate 'ghost': no such controller" in result.errors
    assert result.activated == () and result.deactivated == ()
    assert modes.active_controllers() == ["jsb", "zero"]
    assert JOURNAL == []


def test_best_effort_drops_unconfigured_and_already_active_controllers(
    cm: ControllerManager,
) -> None:
    add(cm, "jsb", "bar/JointStateBroadcaster")
    add(cm, "raw", configure=False)
    add(cm, "zero", "bar/ZeroTorqueController")
    assert cm.switch_controller(activate=["jsb"]).ok
    result = cm.switch_controller(
        activate=["raw", "jsb", "zero"], strictness=Strictness.BEST_EFFORT
    )
    assert result.activated == ("zero",)
    assert len(result.errors) == 2
    assert any("raw" in e and "unconfigured" in e for e in result.errors)
    assert any("jsb" in e and "already active" in e for e in result.errors)
    assert cm.active_controllers() == ["jsb", "zero"]


def test_best_effort_drops_deactivation_of_an_inactive_controller(
    modes: ControllerManager,
) -> None:
    result = modes.switch_controller(
        activate=["a"], deactivate=["zero", "b"], strictness=Strictness.BEST_EFFORT
    )
    assert result.activated == ("a",)
    assert result.deactivated == ("zero",)
    assert result.errors == ("cannot deactivate b: it is not active",)


def test_best_effort_with_nothing_wrong_is_ok(modes: ControllerManager) -> None:
    result = modes.switch_controller(
        activate=["a"], deactivate=["zero"], strictness=Strictness.BEST_EFFORT
    )
    assert result.ok
    assert result.errors == ()


# -------------------------------------------------------------------- conflicts


@BOTH
def test_conflict_with_an_active_controller_not_being_deactivated_fails(
    modes: ControllerManager, strictness: Strictness
) -> None:
    result = modes.switch_controller(activate=["a"], strictness=strictness)
    assert not result.ok
    assert len(result.errors) == 1
    error = result.errors[0]
    assert error.startswith("a claims 20 command interfaces already held by zero")
    assert "j0/position" in error
    assert result.activated == () and result.deactivated == ()
    assert modes.active_controllers() == ["jsb", "zero"]
    assert JOURNAL == []


@BOTH
def test_two_controllers_wanting_the_same_interface_in_one_request_fail(
    modes: ControllerManager, strictness: Strictness
) -> None:
    result = modes.switch_controller(
        activate=["a", "b"], deactivate=["zero"], strictness=strictness
    )
    assert not result.ok
    assert any("b claims 20 command interfaces already held by a" in e for e in result.errors)
    assert modes.active_controllers() == ["jsb", "zero"], "nothing may change, not even zero"
    assert JOURNAL == []


@BOTH
def test_partial_overlap_is_a_conflict_naming_the_shared_interface(
    cm: ControllerManager, strictness: Strictness
) -> None:
    add(cm, "arm", joints=["j2", "j3"])
    add(cm, "wrist", joints=["j3"], interfaces=["damping"])
    assert cm.switch_controller(activate=["arm"]).ok
    result = cm.switch_controller(activate=["wrist"], strictness=strictness)
    assert not result.ok
    assert result.errors == (
        "wrist claims 1 command interfaces already held by arm (e.g. j3/damping)",
    )


@BOTH
def test_conflict_in_best_effort_also_keeps_the_dropped_errors(
    modes: ControllerManager, strictness: Strictness
) -> None:
    result = modes.switch_controller(activate=["ghost", "a"], strictness=strictness)
    assert not result.ok
    assert modes.active_controllers() == ["jsb", "zero"]
    assert any("ghost" in e for e in result.errors)


def test_disjoint_claims_may_be_active_together(cm: ControllerManager) -> None:
    add(cm, "legs", joints=["j0", "j1"])
    add(cm, "arms", joints=["j2", "j3"])
    result = cm.switch_controller(activate=["legs", "arms"])
    assert result.ok
    assert cm.active_controllers() == ["legs", "arms"]


def test_different_interfaces_of_one_joint_may_be_held_by_two_controllers(
    cm: ControllerManager,
) -> None:
    add(cm, "pos", joints=["j0"], interfaces=["position", "stiffness"])
    add(cm, "damp", joints=["j0"], interfaces=["damping"])
    assert cm.switch_controller(activate=["pos", "damp"]).ok


def test_broadcaster_never_conflicts(modes: ControllerManager) -> None:
    modes.load_controller("jsb2", "bar/JointStateBroadcaster", {"topic": "/other"})
    assert modes.configure_controller("jsb2") is ReturnType.OK
    assert modes.switch_controller(activate=["jsb2"]).ok


# ---------------------------------------------------------- activation failures


@pytest.mark.parametrize("type_name", ["test/FailedActivate", "test/RaisingActivate"])
def test_strict_failed_activation_rolls_back_to_the_previous_controller(
    cm: ControllerManager, clock: Clock, type_name: str
) -> None:
    add(cm, "jsb", "bar/JointStateBroadcaster")
    add(cm, "prev", value=0.3)
    add(cm, "bad", type_name)
    assert cm.switch_controller(activate=["jsb", "prev"]).ok
    JOURNAL.clear()

    result = cm.switch_controller(activate=["bad"], deactivate=["prev"])

    assert not result.ok
    assert result.activated == () and result.deactivated == ()
    assert len(result.errors) == 1
    assert result.errors[0].startswith("bad failed to activate: on_activate ")
    if type_name == "test/RaisingActivate":
        assert "raised ControllerExploded: activate exploded" in result.errors[0]
    else:
        assert "returned ReturnType.ERROR" in result.errors[0]
    assert states_of(cm) == {"jsb": "active", "prev": "active", "bad": "inactive"}
    assert JOURNAL == [("prev", "on_deactivate"), ("bad", "on_activate"),
                       ("prev", "on_activate")]
    step(cm, clock)
    assert np.all(cm.table.commands[:, :2] == 0.3), "prev's commands reach hardware again"
    assert np.all(np.isfinite(cm.table.commands))


def test_strict_failed_activation_also_undoes_the_activations_before_it(
    cm: ControllerManager,
) -> None:
    add(cm, "legs", joints=["j0", "j1"])
    add(cm, "bad", "test/FailedActivate", joints=["j2", "j3"])
    result = cm.switch_controller(activate=["legs", "bad"])
    assert not result.ok
    assert cm.active_controllers() == []
    assert JOURNAL[-1] == ("legs", "on_deactivate")


def test_best_effort_failed_activation_keeps_the_others(cm: ControllerManager) -> None:
    add(cm, "legs", joints=["j0", "j1"])
    add(cm, "bad", "test/FailedActivate", joints=["j2", "j3"])
    result = cm.switch_controller(activate=["legs", "bad"], strictness=Strictness.BEST_EFFORT)
    assert not result.ok
    assert result.activated == ("legs",)
    assert result.errors == ("bad failed to activate: on_activate returned ReturnType.ERROR",)
    assert states_of(cm) == {"legs": "active", "bad": "inactive"}


def test_a_failed_activation_holds_no_interfaces_and_leaves_no_garbage(
    cm: ControllerManager, clock: Clock
) -> None:
    add(cm, "bad", "test/RaisingActivate")
    add(cm, "good", value=0.1)
    assert not cm.switch_controller(activate=["bad"]).ok
    step(cm, clock)
    assert np.all(np.isfinite(cm.table.commands)), "NaN written in on_activate leaked"
    assert cm.switch_controller(activate=["good"]).ok, "bad still holds its claims"
    assert cm.controller("bad").command.size == 0


def test_a_raising_on_deactivate_still_releases_the_claims(cm: ControllerManager) -> None:
    add(cm, "sticky", "test/RaisingDeactivate")
    add(cm, "next")
    assert cm.switch_controller(activate=["sticky"]).ok
    result = cm.switch_controller(activate=["next"], deactivate=["sticky"])
    assert result.ok
    assert states_of(cm) == {"sticky": "inactive", "next": "active"}


# ------------------------------------------------------------------- fallbacks


def test_a_fallback_must_be_loaded_before_the_primary_can_be_activated(
    cm: ControllerManager,
) -> None:
    add(cm, "primary", fallbacks=["damping"])
    result = cm.switch_controller(activate=["primary"])
    assert not result.ok
    assert result.errors == (
        "cannot activate primary: its fallback controller 'damping' is not loaded",
    )
    assert cm.active_controllers() == []


def test_a_fallback_must_be_configured_before_the_primary_can_be_activated(
    cm: ControllerManager,
) -> None:
    add(cm, "primary", fallbacks=["damping"])
    add(cm, "damping", "bar/DampingController", configure=False)
    result = cm.switch_controller(activate=["primary"])
    assert result.errors == (
        "cannot activate primary: its fallback controller damping is not configured",
    )
    assert cm.configure_controller("damping") is ReturnType.OK
    assert cm.switch_controller(activate=["primary"]).ok


def test_best_effort_drops_a_primary_whose_fallback_is_missing(cm: ControllerManager) -> None:
    add(cm, "primary", joints=["j0"], fallbacks=["ghost"])
    add(cm, "other", joints=["j1"])
    result = cm.switch_controller(
        activate=["primary", "other"], strictness=Strictness.BEST_EFFORT
    )
    assert result.activated == ("other",)
    assert "fallback controller 'ghost' is not loaded" in result.errors[0]
