"""ModeChart on the shipped chart, with a switcher that records what it is asked."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

from bar.control import Strictness, SwitchPlan, SwitchResult
from bar.modes import machine as machine_module
from bar.modes.machine import ChartModel, ModeChart
from bar.modes.spec import Chart, load_chart, parse_chart

ROOT = Path(__file__).resolve().parents[3]
SHIPPED = ROOT / "statecharts/mode_manager.yaml"
STIFF = ("standby", "remote", "locomotion")


class Switch:
    """Records every controller it is asked to plan for; plans as ``result`` says.

    A plan is accepted when ``result.ok`` (refused with its errors otherwise); committing
    an accepted plan makes its controller the active one, unless ``commit_result`` says
    the commit fails (then nothing changes, as the manager's rollback leaves it).
    """

    def __init__(self) -> None:
        self.calls: list[str] = []
        self.commits: list[str] = []
        self.result = SwitchResult(True)
        self.commit_result = SwitchResult(True)
        self.robot = ["zero_torque_controller"]

    def plan(self, controller: str) -> SwitchPlan:
        self.calls.append(controller)
        if not self.result.ok:
            return SwitchPlan((), (), Strictness.STRICT, self.result.errors, accepted=False)
        return SwitchPlan((controller,), tuple(self.robot), Strictness.STRICT)

    def commit(self, plan: SwitchPlan) -> SwitchResult:
        self.commits.extend(plan.activate)
        if self.commit_result.ok:
            self.robot = list(plan.activate)
        return self.commit_result

    def active(self) -> list[str]:
        return list(self.robot)


@pytest.fixture(scope="module")
def chart() -> Chart:
    return load_chart(SHIPPED)


@pytest.fixture
def switch() -> Switch:
    return Switch()


@pytest.fixture
def mc(chart: Chart, switch: Switch) -> ModeChart:
    return ModeChart(chart, switch)


def drive_to(mc: ModeChart, state: str) -> None:
    """Take the operator path from zero_torque to ``state``."""
    path = {"zero_torque": [], "damping": ["damp"], "standby": ["damp", "load"],
            "remote": ["damp", "load", "start_remote"],
            "locomotion": ["damp", "load", "start_locomotion"]}[state]
    mc.set_guards(safety_ok=True, standby_finished=True)
    for event in path:
        assert mc.send(event).moved, (event, mc.state)
    mc.set_guards(safety_ok=False, standby_finished=False)
    assert mc.state == state


# --------------------------------------------------------------------- basics
def test_zero_torque_is_initial_and_nothing_is_switched_at_start(
    mc: ModeChart, switch: Switch
) -> None:
    assert mc.state == "zero_torque"
    assert mc.controller == "zero_torque_controller"
    assert not mc.is_terminated
    assert switch.calls == []


def test_damp_load_start_remote_path_switches_each_controller(
    mc: ModeChart, switch: Switch
) -> None:
    out = mc.send("damp")
    assert (out.moved, out.source, out.target) == (True, "zero_torque", "damping")
    assert out.message == "damp: zero_torque → damping"
    mc.set_guards(safety_ok=True)
    assert mc.send("load").target == "standby"
    assert mc.controller == "standby_controller"
    mc.set_guards(standby_finished=True)
    out = mc.send("start_remote")
    assert (out.moved, out.source, out.target) == (True, "standby", "remote")
    assert mc.controller == "remote_policy_controller"
    assert switch.calls == ["damping_controller", "standby_controller",
                            "remote_policy_controller"]


def test_start_locomotion_from_finished_standby(mc: ModeChart, switch: Switch) -> None:
    drive_to(mc, "standby")
    switch.calls.clear()
    mc.set_guards(standby_finished=True)
    out = mc.send("start_locomotion")
    assert out.moved and mc.state == "locomotion"
    assert mc.controller == "rl_policy_controller"
    assert switch.calls == ["rl_policy_controller"]


@pytest.mark.parametrize("state", STIFF)
def test_damp_from_every_stiff_state_goes_to_damping(
    mc: ModeChart, switch: Switch, state: str
) -> None:
    drive_to(mc, state)
    switch.calls.clear()
    out = mc.send("damp")
    assert (out.moved, out.source, out.target) == (True, state, "damping")
    assert switch.calls == ["damping_controller"]


@pytest.mark.parametrize("state", STIFF)
@pytest.mark.parametrize("safety_ok", [False, True])
@pytest.mark.parametrize("finished", [False, True])
def test_safety_fault_from_every_stiff_state_goes_to_damping_whatever_the_guards(
    chart: Chart, state: str, safety_ok: bool, finished: bool
) -> None:
    switch = Switch()
    mc = ModeChart(chart, switch)
    drive_to(mc, state)
    switch.calls.clear()
    mc.set_guards(safety_ok=safety_ok, standby_finished=finished)
    out = mc.send("safety_fault")
    assert (out.moved, out.source, out.target) == (True, state, "damping")
    assert switch.calls == ["damping_controller"]


def test_start_remote_before_standby_finished_is_refused_with_the_reason(
    mc: ModeChart, switch: Switch
) -> None:
    drive_to(mc, "standby")
    switch.calls.clear()
    out = mc.send("start_remote")
    assert not out.moved
    assert mc.state == "standby"
    assert out.reason == "standby not finished"
    assert out.message == "start_remote refused: standby not finished"
    assert mc.send("start_locomotion").message == \
        "start_locomotion refused: standby not finished"
    assert switch.calls == []


def test_load_while_safety_not_ok_is_refused(mc: ModeChart, switch: Switch) -> None:
    drive_to(mc, "damping")
    switch.calls.clear()
    out = mc.send("load")
    assert out.message == "load refused: safety not ok"
    assert mc.state == "damping" and switch.calls == []


@pytest.mark.parametrize("state,event", [
    ("zero_torque", "load"), ("zero_torque", "start_remote"), ("damping", "start_remote"),
    ("damping", "damp"), ("remote", "load"), ("damping", "safety_fault"),
])
def test_an_event_with_no_transition_is_refused_and_says_so(
    mc: ModeChart, switch: Switch, state: str, event: str
) -> None:
    drive_to(mc, state)
    switch.calls.clear()
    out = mc.send(event)
    assert not out.moved and mc.state == state
    assert out.reason == f"no {event} transition from {state}"
    assert switch.calls == []


# ----------------------------------------------------------- refused switches
@pytest.mark.parametrize("state,event,guards", [
    ("zero_torque", "damp", {}),
    ("damping", "load", {"safety_ok": True}),
    ("standby", "start_remote", {"standby_finished": True}),
    ("standby", "start_locomotion", {"standby_finished": True}),
    ("remote", "damp", {}),
])
def test_a_refused_switch_leaves_the_chart_where_it_was_and_says_why(
    mc: ModeChart, switch: Switch, state: str, event: str, guards: dict[str, bool]
) -> None:
    drive_to(mc, state)
    switch.result = SwitchResult(False, errors=("x",))
    switch.calls.clear()
    mc.set_guards(**guards)
    out = mc.send(event)
    assert not out.moved
    assert (out.source, out.target) == (state, state)
    assert mc.state == state
    assert out.reason == "switch refused: x"
    assert out.message == f"{event} refused: switch refused: x"
    assert len(switch.calls) == 1
    # and once the manager agrees, the same event goes through
    switch.result = SwitchResult(True)
    assert mc.send(event).moved


# ------------------------------------------------------------------ fallbacks
def test_fallback_edges_follow_the_manager_without_calling_the_switch(
    mc: ModeChart, switch: Switch
) -> None:
    drive_to(mc, "remote")
    switch.calls.clear()
    out = mc.send("fallback")
    assert (out.moved, out.target) == (True, "damping")
    out = mc.send("fallback")
    assert (out.moved, out.target) == (True, "zero_torque")
    assert mc.controller == "zero_torque_controller"
    out = mc.send("fallback")
    assert not out.moved and out.reason == "no fallback transition from zero_torque"
    assert switch.calls == []


def test_fallback_is_taken_even_while_the_switch_would_refuse(
    mc: ModeChart, switch: Switch
) -> None:
    drive_to(mc, "locomotion")
    switch.result = SwitchResult(False, errors=("manager busy",))
    assert mc.send("fallback").moved
    assert mc.state == "damping"


# ------------------------------------------------------- callback exceptions
class ArmedGuardModel(ChartModel):
    """A chart model whose ``standby_finished`` guard raises once armed."""

    armed = False

    @property  # type: ignore[override]
    def standby_finished(self) -> bool:
        if self.armed:
            raise RuntimeError("standby_finished guard exploded")
        return bool(self.__dict__.get("_standby_finished", False))

    @standby_finished.setter
    def standby_finished(self, value: bool) -> None:
        self.__dict__["_standby_finished"] = value


def test_an_exception_in_a_guard_goes_to_the_error_state_and_is_logged(
    chart: Chart, switch: Switch, monkeypatch: pytest.MonkeyPatch,
    caplog: pytest.LogCaptureFixture,
) -> None:
    monkeypatch.setattr(machine_module, "ChartModel", ArmedGuardModel)
    mc = ModeChart(chart, switch)
    assert isinstance(mc.model, ArmedGuardModel)
    drive_to(mc, "standby")
    switch.calls.clear()
    mc.model.armed = True  # type: ignore[attr-defined]
    with caplog.at_level(logging.ERROR, logger="bar.modes.machine"):
        out = mc.send("start_remote")
    assert mc.state == chart.spec.error_state == "damping"
    assert out.target == "damping"
    assert "standby_finished guard exploded" in out.error
    assert switch.calls == ["damping_controller"]  # never the policy it was guarding
    assert [str(e) for e in mc.model.errors] == ["standby_finished guard exploded"]
    logged = [r for r in caplog.records if r.name == "bar.modes.machine"]
    assert logged and logged[0].levelno == logging.ERROR
    assert "standby_finished guard exploded" in logged[0].getMessage()
    assert "going to damping" in logged[0].getMessage()


@pytest.mark.parametrize("hook,state,event", [
    ("on_enter_remote", "standby", "start_remote"),
    ("on_exit_standby", "standby", "start_locomotion"),
    ("on_enter_standby", "damping", "load"),
    ("on_enter_damping", "zero_torque", "damp"),
])
def test_an_exception_in_a_model_callback_goes_to_the_error_state_and_is_logged(
    chart: Chart, switch: Switch, monkeypatch: pytest.MonkeyPatch,
    caplog: pytest.LogCaptureFixture, hook: str, state: str, event: str,
) -> None:
    raised: list[str] = []

    def explode(self: ChartModel) -> None:
        raised.append(hook)
        if len(raised) == 1:  # the error state's own entry must not raise again
            raise ValueError(f"{hook} exploded")

    monkeypatch.setattr(ChartModel, hook, explode, raising=False)
    mc = ModeChart(chart, switch)  # hooks are looked up when the machine is created
    drive_to(mc, state)
    assert raised == []
    mc.set_guards(safety_ok=True, standby_finished=True)
    with caplog.at_level(logging.ERROR, logger="bar.modes.machine"):
        out = mc.send(event)
    assert raised and raised[0] == hook
    assert mc.state == "damping"
    assert out.error == repr(ValueError(f"{hook} exploded"))
    assert mc.model.errors and str(mc.model.errors[0]) == f"{hook} exploded"
    assert switch.calls[-1] == "damping_controller"
    assert any(f"{hook} exploded" in r.getMessage() and r.levelno == logging.ERROR
               for r in caplog.records)


def test_an_exception_in_the_switch_is_not_swallowed(chart: Chart) -> None:
    class Broken(Switch):
        def plan(self, controller: str) -> SwitchPlan:
            raise RuntimeError(f"cannot reach the manager for {controller}")

    mc = ModeChart(chart, Broken())
    with pytest.raises(RuntimeError, match="cannot reach the manager for damping_controller"):
        mc.send("damp")
    assert mc.state == "zero_torque"


# ------------------------------------------------------------------------ quit
@pytest.mark.parametrize("state", ["zero_torque", "damping", *STIFF])
def test_quit_terminates_from_every_state(mc: ModeChart, switch: Switch, state: str) -> None:
    drive_to(mc, state)
    out = mc.send("quit")
    assert out.moved and out.target == "finished"
    assert mc.is_terminated
    assert mc.state == "finished"
    after = mc.send("damp")
    assert not after.moved and after.reason == "the run has ended"


# ------------------------------------------------- guards are checked first
def chart_with_two_guarded_starts() -> Chart:
    """start_remote from standby: to remote when finished, else back to damping."""
    text = SHIPPED.read_text().replace(
        "    - {event: start_locomotion, source: standby,",
        "    - {event: start_remote, source: standby, target: damping, "
        "guard: not standby_finished}\n"
        "    - {event: start_locomotion, source: standby,",
    )
    return parse_chart(text)


@pytest.mark.parametrize("finished,target,controller", [
    (False, "damping", "damping_controller"),
    (True, "remote", "remote_policy_controller"),
])
def test_a_transition_whose_guard_fails_asks_for_no_switch(
    switch: Switch, finished: bool, target: str, controller: str
) -> None:
    mc = ModeChart(chart_with_two_guarded_starts(), switch)
    drive_to(mc, "standby")
    switch.calls.clear()
    mc.set_guards(standby_finished=finished)
    out = mc.send("start_remote")
    assert out.moved and mc.state == target
    assert switch.calls == [controller]


# -------------------------------------------------------- plan, then commit
def test_the_validator_only_plans_and_the_action_commits(mc: ModeChart, switch: Switch) -> None:
    assert mc.send("damp").moved
    assert switch.calls == ["damping_controller"]  # planned once
    assert switch.commits == ["damping_controller"]  # and committed once
    switch.result = SwitchResult(False, errors=("x",))
    mc.set_guards(safety_ok=True)
    assert not mc.send("load").moved
    assert switch.calls == ["damping_controller", "standby_controller"]
    assert switch.commits == ["damping_controller"]  # a refused plan is never committed


def test_the_validator_reads_the_guard_from_the_chart_not_from_the_machine(
    chart: Chart, switch: Switch
) -> None:
    model = ChartModel(chart, switch)

    class State:
        def __init__(self, sid: str) -> None:
            self.id = sid

    model.standby_finished = False  # type: ignore[attr-defined]
    model.request_switch(event="start_remote", source=State("standby"), target=State("remote"))
    assert switch.calls == []  # its guard does not hold: no plan asked for
    model.standby_finished = True  # type: ignore[attr-defined]
    model.request_switch(event="start_remote", source=State("standby"), target=State("remote"))
    assert switch.calls == ["remote_policy_controller"]
    assert switch.commits == []  # planning is all a validator does


class FailingCommit(Switch):
    """Commits fail; afterwards the robot is where ``robot_after`` says."""

    def __init__(self, robot_after: list[str] | None = None) -> None:
        super().__init__()
        self.robot_after = robot_after
        self.fail = False

    def commit(self, plan: SwitchPlan) -> SwitchResult:
        if not self.fail:
            return super().commit(plan)
        self.commits.extend(plan.activate)
        if self.robot_after is not None:
            self.robot = list(self.robot_after)
        return SwitchResult(False, errors=(f"{plan.activate[0]} failed to activate: boom",))


def test_a_commit_that_fails_leaves_the_chart_where_the_robot_is(chart: Chart) -> None:
    switch = FailingCommit()  # the manager rolled back: the robot is where it was
    mc = ModeChart(chart, switch)
    drive_to(mc, "standby")
    switch.fail = True
    mc.set_guards(standby_finished=True)
    out = mc.send("start_remote")
    assert (out.moved, out.source, out.target) == (False, "standby", "standby")
    assert mc.state == "standby" and mc.controller == "standby_controller"
    assert out.reason == "switch refused: remote_policy_controller failed to activate: boom"
    assert switch.commits[-1] == "remote_policy_controller"


def test_after_a_failed_commit_the_chart_follows_the_robot_wherever_it_is(
    chart: Chart
) -> None:
    switch = FailingCommit(robot_after=["damping_controller"])
    mc = ModeChart(chart, switch)
    drive_to(mc, "standby")
    switch.fail = True
    mc.set_guards(standby_finished=True)
    out = mc.send("start_locomotion")
    assert mc.state == "damping" and mc.controller == switch.robot[0]
    assert (out.moved, out.source, out.target) == (True, "standby", "damping")
    assert out.reason.startswith("switch refused: rl_policy_controller failed to activate")


def test_after_a_failed_commit_with_no_controller_active_the_chart_stays_where_it_was(
    chart: Chart
) -> None:
    switch = FailingCommit(robot_after=[])
    mc = ModeChart(chart, switch)
    drive_to(mc, "damping")
    switch.fail = True
    mc.set_guards(safety_ok=True)
    out = mc.send("load")
    assert (out.moved, mc.state) == (False, "damping")
    assert out.reason.startswith("switch refused: standby_controller failed")


def test_a_quit_whose_commit_fails_still_ends_the_run(chart: Chart) -> None:
    switch = FailingCommit()
    mc = ModeChart(chart, switch)
    drive_to(mc, "remote")
    switch.fail = True
    out = mc.send("quit")
    assert mc.is_terminated and mc.state == "finished"
    assert out.moved and out.reason.startswith("switch refused: damping_controller failed")


def test_the_follow_edges_exist_only_in_the_running_chart(chart: Chart) -> None:
    running = {e.id for e in machine_module.build_machine_class(chart, running=True).events}
    plain = {e.id for e in machine_module.build_machine_class(chart).events}
    follow = {machine_module.FOLLOW_PREFIX + s for s in machine_module.follow_targets(chart)}
    assert follow and follow <= running and not follow & plain
    assert running - follow == plain
    assert machine_module.follow_targets(chart) == [
        "zero_torque", "damping", "standby", "remote", "locomotion"]
