"""ControllerManager.plan_switch and commit: a plan checks and changes nothing; commit acts."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from control_rig import LIMITS, UPDATE_RATE, add, states_of
from failing_controllers import JOURNAL

from bar.control import ControllerManager, Strictness, SwitchPlan, SwitchResult


@pytest.fixture
def modes(cm: ControllerManager) -> ControllerManager:
    """A broadcaster and zero torque active; two mode controllers a, b; a half-joint one."""
    add(cm, "jsb", "bar/JointStateBroadcaster")
    add(cm, "zero", "bar/ZeroTorqueController")
    add(cm, "a", value=0.1, fallbacks=["zero"])
    add(cm, "b", value=0.2)
    add(cm, "half", joints=["j0", "j1"], value=0.3)
    add(cm, "bad", "test/FailedActivate")
    add(cm, "unconfigured", configure=False)
    assert cm.switch_controller(activate=["jsb", "zero"]).ok
    JOURNAL.clear()
    return cm


def snapshot(cm: ControllerManager) -> tuple[Any, ...]:
    """Everything a switch could change: lifecycle, active order, rows, tables, loans."""
    return (
        states_of(cm),
        cm.active_controllers(),
        cm.list_controllers(),
        cm.table.commands.copy(),
        cm.table.states.copy(),
        {n: (cm.controller(n).command.copy(), cm.controller(n).state.copy())
         for n in cm.active_controllers()},
    )


def same(a: tuple[Any, ...], b: tuple[Any, ...]) -> bool:
    arrays_equal = np.array_equal(a[3], b[3]) and np.array_equal(a[4], b[4])
    loans_equal = a[5].keys() == b[5].keys() and all(
        np.array_equal(a[5][k][0], b[5][k][0]) and np.array_equal(a[5][k][1], b[5][k][1])
        for k in a[5])
    return a[:3] == b[:3] and arrays_equal and loans_equal


REQUESTS = [
    # (activate, deactivate, strictness, accepted, ok)
    (["a"], ["zero"], Strictness.STRICT, True, True),
    (["a", "b"], ["zero"], Strictness.STRICT, False, False),  # a and b clash
    (["nope"], ["zero"], Strictness.BEST_EFFORT, False, False),  # a typo: refused
    (["unconfigured"], ["zero"], Strictness.STRICT, False, False),
    (["b"], ["zero", "a"], Strictness.BEST_EFFORT, True, False),  # a not active: dropped
    (["bad"], ["zero"], Strictness.STRICT, True, True),  # would fail only when committed
    (["half"], [], Strictness.STRICT, False, False),  # zero holds j0, j1
    ([], [], Strictness.STRICT, True, True),
]


@pytest.mark.parametrize("activate,deactivate,strictness,accepted,ok", REQUESTS)
def test_a_plan_changes_nothing_and_calls_no_hook_accepted_or_refused(
    modes: ControllerManager, activate: list[str], deactivate: list[str],
    strictness: Strictness, accepted: bool, ok: bool,
) -> None:
    before = snapshot(modes)
    plan = modes.plan_switch(activate, deactivate, strictness)
    assert (plan.accepted, plan.ok) == (accepted, ok)
    assert same(snapshot(modes), before)
    assert JOURNAL == []  # no lifecycle hook of any controller was called
    # planning again gives the same plan: nothing moved
    assert modes.plan_switch(activate, deactivate, strictness) == plan


@pytest.mark.parametrize("activate,deactivate,strictness,accepted,ok", REQUESTS)
def test_commit_of_a_plan_does_what_switch_controller_does(
    registry: Any, clock: Any, bus: Any, activate: list[str], deactivate: list[str],
    strictness: Strictness, accepted: bool, ok: bool,
) -> None:
    def fresh() -> ControllerManager:
        cm = ControllerManager(LIMITS, UPDATE_RATE, bus, clock.now, registry)
        add(cm, "jsb", "bar/JointStateBroadcaster")
        add(cm, "zero", "bar/ZeroTorqueController")
        add(cm, "a", value=0.1, fallbacks=["zero"])
        add(cm, "b", value=0.2)
        add(cm, "half", joints=["j0", "j1"], value=0.3)
        add(cm, "bad", "test/FailedActivate")
        add(cm, "unconfigured", configure=False)
        assert cm.switch_controller(activate=["jsb", "zero"]).ok
        return cm

    one, two = fresh(), fresh()
    JOURNAL.clear()
    planned = one.commit(one.plan_switch(activate, deactivate, strictness))
    hooks_planned = list(JOURNAL)
    JOURNAL.clear()
    direct = two.switch_controller(activate, deactivate, strictness)
    assert planned == direct
    assert hooks_planned == list(JOURNAL)
    assert states_of(one) == states_of(two)
    assert one.active_controllers() == two.active_controllers()
    assert planned.ok == (ok and "bad" not in activate)  # bad fails only at commit


def test_a_plan_names_what_would_be_deactivated_and_activated(modes: ControllerManager) -> None:
    plan = modes.plan_switch(["a"], ["zero"])
    assert (plan.activate, plan.deactivate, plan.errors) == (("a",), ("zero",), ())
    assert plan.message == "switch planned: deactivate zero; activate a"
    refused = modes.plan_switch(["a", "b"], ["zero"])
    assert (refused.activate, refused.deactivate) == ((), ())
    assert refused.message.startswith("switch refused: b claims 20 command interfaces")
    dropped = modes.plan_switch(["b"], ["zero", "a"], Strictness.BEST_EFFORT)
    assert (dropped.activate, dropped.deactivate) == (("b",), ("zero",))
    assert dropped.errors == ("cannot deactivate a: it is not active",)


def test_a_plan_is_frozen(modes: ControllerManager) -> None:
    plan = modes.plan_switch(["a"], ["zero"])
    with pytest.raises(AttributeError):
        plan.activate = ("b",)  # type: ignore[misc]


def test_a_refused_plan_commits_nothing(modes: ControllerManager) -> None:
    before = snapshot(modes)
    result = modes.commit(modes.plan_switch(["a", "b"], ["zero"]))
    assert not result.ok and result.activated == () and result.deactivated == ()
    assert same(snapshot(modes), before) and JOURNAL == []


def test_an_activation_failing_at_commit_rolls_back_under_strict(
    modes: ControllerManager,
) -> None:
    plan = modes.plan_switch(["bad"], ["zero"])
    assert plan.ok
    result = modes.commit(plan)
    assert not result.ok
    assert result.errors == ("bad failed to activate: on_activate returned ReturnType.ERROR",)
    assert modes.active_controllers() == ["jsb", "zero"]  # zero is back
    assert JOURNAL == [("bad", "on_activate")]  # (zero is bar's own: not journaled)
    assert states_of(modes)["bad"] == "inactive"


def test_a_stale_plan_is_planned_again_before_it_is_committed(
    modes: ControllerManager,
) -> None:
    plan = modes.plan_switch(["a"], ["zero"])
    assert modes.switch_controller(activate=["b"], deactivate=["zero"]).ok
    # The plan said deactivate zero; zero is no longer active and b holds a's interfaces:
    # committing the old plan as it was would leave two controllers on the same joints.
    result = modes.commit(plan)
    assert not result.ok
    assert "cannot deactivate zero: it is not active" in result.errors
    assert modes.active_controllers() == ["jsb", "b"]


def test_a_plan_made_by_hand_is_planned_from_its_request(modes: ControllerManager) -> None:
    by_hand = SwitchPlan(("b",), (), Strictness.STRICT, requested_activate=("a",),
                         requested_deactivate=("zero",))
    assert modes.commit(by_hand) == SwitchResult(True, ("a",), ("zero",))
    assert modes.active_controllers() == ["jsb", "a"]
