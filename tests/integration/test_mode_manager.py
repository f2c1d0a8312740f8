"""The mode manager on the whole bar_lite stack, on mock hardware, driven like an operator.

Joy samples go out on ``/joy`` and the loop then ticks 12 times (one 50 Hz mode-manager
period is 10 ticks at 500 Hz); triggers are ``mode_manager.trigger``. Time is simulated:
nothing here measures the wall clock.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from concurrent.futures import Future
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from bar.control import DAMPING, STIFFNESS, ControllerRegistry, ReturnType
from bar.controllers import BUILTIN_CONTROLLERS
from bar.hardware import MockHardware, MockHardwareSpec
from bar.modes import mode_manager as mode_manager_module
from bar.modes.mode_manager import ModeManager
from bar.msgs import ControlMode, Header, Joy, StandbyState
from bar.runtime import ControlLoop, Stack, build_stack
from bar.topics import CONTROL_MODE, MODE_TRIGGER_PREFIX
from bar.transport import reliable
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[2]
REPORT = validate_path(ROOT / "configs/bar_lite.yaml")
assert REPORT.loaded is not None and REPORT.chart is not None, REPORT.problems
LOADED, CHART = REPORT.loaded, REPORT.chart
RATE = LOADED.config.controller_manager.update_rate
A, B, X, L1, R1, BACK = 0, 1, 2, 4, 5, 6
JOY_TICKS = 12
DAMPING_GAINS = np.asarray(LOADED.params["damping_controller"].damping, dtype=float)


def faultable(cls: type) -> type:
    """A subclass whose next ``update()`` can be told to return ERROR or to raise."""

    class Faultable(cls):  # type: ignore[misc, valid-type]
        fail_next: str = ""

        def update(self, time: float, period: float) -> ReturnType:
            mode, self.fail_next = self.fail_next, ""
            if mode == "error":
                return ReturnType.ERROR
            if mode == "raise":
                raise RuntimeError(f"injected failure in {self.name}.update()")
            return super().update(time, period)

    Faultable.__name__ = f"Faultable{cls.__name__}"
    return Faultable


def faultable_registry() -> ControllerRegistry:
    registry = ControllerRegistry()
    for name, cls in BUILTIN_CONTROLLERS.items():
        registry.register(name, faultable(cls))
    return registry


@dataclass
class Rig:
    """A started stack on mock hardware, with an operator's hands on it."""

    hw: MockHardware
    stack: Stack
    loop: ControlLoop
    held: set[int] = field(default_factory=set)

    @property
    def mm(self) -> ModeManager:
        return self.stack.mode_manager

    def mode_controllers(self) -> list[str]:
        cm = self.stack.manager
        return [c for c in cm.active_controllers() if cm.holds_commands(c)]

    def ticks(self, n: int) -> None:
        for _ in range(n):
            self.loop.tick()

    pad_connected: bool = False

    def __post_init__(self) -> None:
        self.loop.after_write.append(self._pad_keeps_publishing)

    def _pad_keeps_publishing(self, t: float) -> None:
        """A connected pad publishes its buttons at 50 Hz, pressed or not."""
        if self.pad_connected and self.loop.ticks % 10 == 0:
            self._publish_joy()

    def _publish_joy(self) -> None:
        buttons = [1 if i in self.held else 0 for i in range(11)]
        self.stack.bus.publisher("/joy").publish(
            Joy(Header(self.stack.clock.now()), [0.0] * 8, buttons))

    def joy(self, *held: int) -> None:
        """Publish a sample with exactly ``held`` down, then let the mode manager see it."""
        self.pad_connected = True
        self.held = set(held)
        self._publish_joy()
        self.ticks(JOY_TICKS)

    def press(self, *buttons: int) -> None:
        """Press ``buttons`` one after the other, then release them all."""
        for i in range(len(buttons)):
            self.joy(*buttons[: i + 1])
        self.joy()

    def finish_standby(self) -> None:
        standby = self.stack.manager.controller("standby_controller")
        assert self.loop.run_until(lambda: bool(standby.is_finished), timeout=5.0)
        self.ticks(JOY_TICKS)  # a mode-manager tick after the latched state
        assert standby.is_finished

    def to(self, state: str) -> None:
        """Take the usual operator path (triggers) from zero_torque to ``state``."""
        steps = {"damping": ["damp"], "standby": ["damp", "load"],
                 "remote": ["damp", "load", "finish", "start_remote"],
                 "locomotion": ["damp", "load", "finish", "start_locomotion"]}[state]
        for step in steps:
            if step == "finish":
                self.finish_standby()
            else:
                result = self.mm.trigger(step)
                assert result.success, result.message
                self.ticks(2)
        assert self.mm.state == state

    def damping_written(self) -> bool:
        """Whether the commands last written to the hardware are the damping controller's."""
        sent = self.hw.commands
        return bool((sent[:, STIFFNESS] == 0).all()
                    and np.allclose(sent[:, DAMPING], DAMPING_GAINS))


def make_rig(registry: ControllerRegistry | None = None) -> Rig:
    robot = LOADED.robot
    hw = MockHardware(MockHardwareSpec(), robot.joint_names,
                      [j.effort_limit for j in robot.joints])
    stack = build_stack(LOADED, hardware=hw, chart=CHART, registry=registry)
    loop = ControlLoop(stack)
    loop.start()
    return Rig(hw, stack, loop)


@pytest.fixture
def rig() -> Iterator[Rig]:
    r = make_rig()
    yield r
    r.loop.stop()


@pytest.fixture
def frig() -> Iterator[Rig]:
    """A rig whose controllers can be told to fail."""
    r = make_rig(faultable_registry())
    yield r
    r.loop.stop()


# ------------------------------------------------------------------ startup
def test_zero_torque_is_active_before_the_mode_manager_ever_ticks(rig: Rig) -> None:
    assert rig.loop.ticks == 0
    assert rig.mode_controllers() == ["zero_torque_controller"]
    assert "joint_state_broadcaster" in rig.stack.manager.active_controllers()
    assert rig.mm.state == "zero_torque"


# ---------------------------------------------------------- operator session
def test_operator_session_on_the_gamepad(rig: Rig) -> None:
    rig.press(X)
    assert (rig.mm.state, rig.mode_controllers()) == ("damping", ["damping_controller"])
    rig.press(L1, A)
    assert (rig.mm.state, rig.mode_controllers()) == ("standby", ["standby_controller"])

    rig.press(R1, A)  # START before standby finished
    assert rig.mm.state == "standby"
    assert rig.mode_controllers() == ["standby_controller"]
    assert rig.mm.last_refused_intent == "start_remote"
    assert rig.mm.last_refusal_reason == "standby not finished"

    rig.finish_standby()
    rig.press(A, R1)  # the other button first: the combo fires all the same
    assert (rig.mm.state, rig.mode_controllers()) == ("remote", ["remote_policy_controller"])

    rig.press(X)
    rig.press(B, L1)
    assert rig.mm.state == "standby"
    rig.finish_standby()
    rig.press(R1, B)
    assert (rig.mm.state, rig.mode_controllers()) == ("locomotion", ["rl_policy_controller"])
    path = [(r.source, r.target, r.event, r.cause) for r in rig.mm.transitions]
    assert path == [
        ("zero_torque", "damping", "damp", "joy"),
        ("damping", "standby", "load", "joy"),
        ("standby", "remote", "start_remote", "joy"),
        ("remote", "damping", "damp", "joy"),
        ("damping", "standby", "load", "joy"),
        ("standby", "locomotion", "start_locomotion", "joy"),
    ]


def test_a_pad_that_goes_quiet_damps_a_stiff_state(rig: Rig) -> None:
    rig.press(X)
    rig.press(L1, A)
    assert rig.mm.state == "standby"
    rig.pad_connected = False
    timeout = LOADED.config.mode_manager.joy.lost_timeout_s
    rig.ticks(int(timeout * RATE) + 2 * JOY_TICKS)
    assert rig.mm.joy_lost
    assert (rig.mm.state, rig.mode_controllers()) == ("damping", ["damping_controller"])
    assert rig.mm.transitions[-1].cause == "gamepad lost"


def test_holding_a_combo_fires_it_once(rig: Rig) -> None:
    rig.to("standby")
    rig.joy(L1)
    rig.joy(L1, A)  # load again from standby: not a transition, refused once
    refusals = len(rig.mm.refusals)
    for _ in range(5):
        rig.joy(L1, A)
    assert len(rig.mm.refusals) == refusals
    assert rig.mm.state == "standby"


def test_operator_session_with_triggers(rig: Rig) -> None:
    mm = rig.mm
    result = mm.trigger("damp")
    assert (result.success, result.message) == (True, "damp: zero_torque → damping")
    assert rig.mode_controllers() == ["damping_controller"]
    assert mm.trigger("load").success
    assert rig.mode_controllers() == ["standby_controller"]
    refused = mm.trigger("start_remote")
    assert (refused.success, refused.message) == (
        False, "start_remote refused: standby not finished")
    refused = mm.trigger("start_locomotion")
    assert refused.message == "start_locomotion refused: standby not finished"
    assert mm.state == "standby"
    rig.finish_standby()
    result = mm.trigger("start_locomotion")
    assert (result.success, result.message) == (True, "start_locomotion: standby → locomotion")
    assert rig.mode_controllers() == ["rl_policy_controller"]
    assert mm.transitions[-1].cause == "trigger"


def test_trigger_services_on_the_bus(rig: Rig) -> None:
    bus = rig.stack.bus
    assert {MODE_TRIGGER_PREFIX + i for i in ("damp", "load", "start_remote", "start_locomotion",
                                         "quit")} <= set(bus.services())
    assert bus.call(MODE_TRIGGER_PREFIX + "damp").success
    answer = bus.call(MODE_TRIGGER_PREFIX + "start_remote")
    assert (answer.success, answer.message) == (
        False, "start_remote refused: no start_remote transition from damping")


def test_unknown_intent_is_refused_and_names_the_known_ones(rig: Rig) -> None:
    result = rig.mm.trigger("jump")
    assert not result.success
    assert "unknown intent 'jump'" in result.message and "start_remote" in result.message
    assert rig.mm.state == "zero_torque"


def test_standby_finished_is_seen_by_a_mode_manager_that_subscribes_late(
    rig: Rig, monkeypatch: pytest.MonkeyPatch
) -> None:
    rig.to("standby")
    rig.finish_standby()
    latched = rig.stack.bus.latest("/standby_controller/state")
    assert isinstance(latched, StandbyState) and latched.is_finished
    rig.ticks(100)  # no new StandbyState is needed for a late subscriber

    # The trigger services are the running mode manager's; the late one must not clash.
    monkeypatch.setattr(rig.stack.bus, "advertise", lambda name, handler: None)
    late = ModeManager(LOADED.config.mode_manager, CHART, rig.stack.manager, rig.stack.bus,
                       rig.stack.clock.now, soft_states=rig.mm.soft_states)
    late.trigger("start_remote")  # sets the guards (and is refused: it starts in zero_torque)
    assert late.chart.model.standby_finished is True  # type: ignore[attr-defined]
    # a manager whose standby never ran does not see it finished
    rig.mm.trigger("damp")
    rig.ticks(2)
    assert rig.mm.trigger("load").success
    rig.ticks(2)
    newest = rig.stack.bus.latest("/standby_controller/state")
    assert not newest.is_finished
    later = ModeManager(LOADED.config.mode_manager, CHART, rig.stack.manager, rig.stack.bus,
                        rig.stack.clock.now, soft_states=rig.mm.soft_states)
    later.trigger("start_remote")
    assert later.chart.model.standby_finished is False  # type: ignore[attr-defined]


def test_running_mode_manager_accepts_start_after_standby_finished_while_it_waited(
    rig: Rig,
) -> None:
    rig.to("standby")
    rig.finish_standby()
    rig.ticks(1000)  # 2 s with no new StandbyState after the finished one
    assert rig.mm.trigger("start_remote").success


# ---------------------------------------------------------------- telemetry
def test_control_mode_is_published_at_tick_rate_with_state_and_refusals(rig: Rig) -> None:
    sub = rig.stack.bus.subscribe(CONTROL_MODE.name, qos=reliable(10_000))
    rig.mm.trigger("damp")
    rig.mm.trigger("start_remote")  # refused: recorded as the last refused intent
    sub.take()
    rig.loop.run_for(1.0)
    messages: list[ControlMode] = sub.take()
    assert abs(len(messages) - LOADED.config.mode_manager.tick_rate_hz) <= 1
    last = messages[-1]
    assert last.state == "damping"
    assert last.active_controller == "damping_controller"
    assert last.last_refused_intent == "start_remote"
    assert last.last_refusal_reason == "no start_remote transition from damping"
    times = [m.time_in_state for m in messages]
    assert times == sorted(times) and times[-1] == pytest.approx(1.0, abs=0.03)
    stamps = [m.header.stamp for m in messages]
    assert np.diff(stamps) == pytest.approx(0.02, abs=0.0021)

    rig.mm.trigger("load")
    rig.ticks(JOY_TICKS)
    fresh = sub.take()[-1]
    assert (fresh.state, fresh.active_controller) == ("standby", "standby_controller")
    assert fresh.time_in_state < 0.03


# ------------------------------------------------------------------ threads
def test_triggers_from_another_thread_get_the_right_answers(rig: Rig) -> None:
    answers: dict[str, object] = {}

    def operator() -> None:
        for intent in ("damp", "start_remote", "load"):
            answers[intent] = rig.mm.trigger(intent)

    thread = threading.Thread(target=operator)
    thread.start()
    # Tick until the operator has all three answers: a tick count would run out first when a
    # loaded machine leaves the operator thread unscheduled (its trigger then times out).
    deadline = time.monotonic() + 120.0
    while thread.is_alive() and time.monotonic() < deadline:
        rig.loop.tick()
    thread.join(timeout=5)
    assert not thread.is_alive()
    damp, start, load = answers["damp"], answers["start_remote"], answers["load"]
    assert (damp.success, damp.message) == (True, "damp: zero_torque → damping")  # type: ignore[attr-defined]
    assert (start.success, start.message) == (  # type: ignore[attr-defined]
        False, "start_remote refused: no start_remote transition from damping")
    assert load.success  # type: ignore[attr-defined]
    assert rig.mm.state == "standby"
    assert rig.mode_controllers() == ["standby_controller"]
    assert [r.cause for r in rig.mm.transitions] == ["trigger", "trigger"]


def test_a_trigger_from_another_thread_is_answered_after_a_crash(rig: Rig) -> None:
    answer: list[object] = []
    thread = threading.Thread(target=lambda: answer.append(rig.mm.trigger("damp")))

    def boom(_: float) -> None:
        raise RuntimeError("mode manager crash while a trigger waits")

    thread.start()
    rig.mm.tick = boom  # type: ignore[method-assign]
    while thread.is_alive():
        rig.loop.tick()
        if rig.loop.ticks > 20 * RATE:
            break
    thread.join(timeout=5)
    assert answer and not answer[0].success  # type: ignore[attr-defined]
    assert "mode manager stopped" in answer[0].message  # type: ignore[attr-defined]


def test_a_trigger_racing_a_halt_is_answered_at_once(
    rig: Rig, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The supervisor halts the node between the trigger's first check and its queueing."""
    mm = rig.mm

    class HaltingFuture(Future):  # type: ignore[type-arg]
        def __init__(self) -> None:
            super().__init__()
            mm.halt("crashed meanwhile")

    monkeypatch.setattr(mode_manager_module, "Future", HaltingFuture)
    answer: list[object] = []
    thread = threading.Thread(target=lambda: answer.append(mm.trigger("damp")))
    thread.start()
    thread.join(timeout=30)
    assert answer, "the trigger never returned"
    assert answer[0].message == (  # type: ignore[attr-defined]
        "damp refused: mode manager stopped (crashed meanwhile)")


# ------------------------------------------------------------------- safety
def ticks_until_damping(rig: Rig, limit: int = 10) -> int:
    for n in range(1, limit + 1):
        rig.loop.tick()
        if rig.mode_controllers() == ["damping_controller"] and rig.damping_written():
            return n
    raise AssertionError(f"still {rig.mode_controllers()} after {limit} ticks")


@pytest.mark.parametrize("state", ["standby", "remote", "locomotion"])
@pytest.mark.parametrize("fault", ["joint_limit", "injected_tilt", "imu_tilt", "motor"])
def test_safety_fault_in_a_stiff_state_has_damping_active_within_two_ticks(
    rig: Rig, state: str, fault: str
) -> None:
    rig.to(state)
    rig.ticks(7)  # anywhere between two mode-manager ticks
    if fault == "joint_limit":
        rig.hw.q[3] = 2.8 + 0.5  # left_knee past its limit and the margin
    elif fault == "injected_tilt":
        rig.stack.safety.inject("tilt")
    elif fault == "imu_tilt":
        rig.hw.imu_orientation[:] = [np.cos(0.6), np.sin(0.6), 0.0, 0.0]
    else:
        rig.hw.motor_fault[5] = True
    assert ticks_until_damping(rig) <= 2
    assert rig.mm.state == "damping"
    assert rig.mm.transitions[-1].event == "safety_fault"
    assert rig.mm.transitions[-1].cause.startswith("safety: ")
    assert not rig.stack.safety.status.ok


def test_safety_fault_in_a_soft_state_changes_nothing(rig: Rig) -> None:
    rig.stack.safety.inject("tilt")
    rig.ticks(20)
    assert (rig.mm.state, rig.mode_controllers()) == ("zero_torque", ["zero_torque_controller"])
    rig.mm.trigger("damp")
    rig.ticks(20)
    assert (rig.mm.state, rig.mode_controllers()) == ("damping", ["damping_controller"])


def test_load_is_refused_while_safety_is_not_ok(rig: Rig) -> None:
    rig.to("damping")
    rig.hw.q[0] = -4.0
    rig.ticks(2)
    result = rig.mm.trigger("load")
    assert (result.success, result.message) == (False, "load refused: safety not ok")
    rig.press(L1, A)
    assert rig.mm.state == "damping"
    assert rig.mm.last_refusal_reason == "safety not ok"
    rig.hw.q[0] = 0.0
    rig.ticks(2)
    assert rig.mm.trigger("load").success


# ---------------------------------------------------------------- fallbacks
@pytest.mark.parametrize("state,controller", [
    ("standby", "standby_controller"), ("remote", "remote_policy_controller"),
    ("locomotion", "rl_policy_controller"),
])
@pytest.mark.parametrize("mode", ["raise", "error"])
def test_controller_fallback_is_followed_by_the_chart_in_the_same_tick(
    frig: Rig, state: str, controller: str, mode: str
) -> None:
    frig.to(state)
    frig.ticks(3)
    frig.stack.manager.controller(controller).fail_next = mode  # type: ignore[attr-defined]
    frig.loop.tick()
    assert frig.loop.fallbacks[-1].failed == controller
    assert frig.mode_controllers() == ["damping_controller"]
    assert frig.mm.state == "damping"
    assert frig.damping_written()  # this tick's commands already came from damping
    record = frig.mm.transitions[-1]
    assert (record.source, record.target, record.event) == (state, "damping", "fallback")
    assert record.cause.startswith(f"fallback: {controller}")


def test_damping_failure_falls_to_zero_torque_and_the_chart_follows(frig: Rig) -> None:
    frig.to("damping")
    frig.stack.manager.controller("damping_controller").fail_next = "raise"  # type: ignore[attr-defined]
    frig.loop.tick()
    assert frig.mode_controllers() == ["zero_torque_controller"]
    assert frig.mm.state == "zero_torque"
    assert not frig.hw.commands.any()


def test_standby_and_damping_failing_together_land_in_zero_torque(frig: Rig) -> None:
    frig.to("standby")
    cm = frig.stack.manager
    cm.controller("standby_controller").fail_next = "error"  # type: ignore[attr-defined]
    cm.controller("damping_controller").fail_next = "raise"  # type: ignore[attr-defined]
    frig.loop.tick()
    assert frig.mode_controllers() == ["zero_torque_controller"]
    assert frig.mm.state == "zero_torque"
    assert [r.target for r in frig.mm.transitions[-2:]] == ["damping", "zero_torque"]
    assert frig.mm.trigger("damp").success  # and the operator can start again


# --------------------------------------------------------- mode-manager crash
@pytest.mark.parametrize("state,soft", [
    ("zero_torque", "zero_torque_controller"), ("standby", "damping_controller"),
    ("locomotion", "damping_controller"), ("remote", "damping_controller"),
])
def test_mode_manager_crash_leaves_the_loop_running_on_a_soft_controller(
    rig: Rig, state: str, soft: str
) -> None:
    if state != "zero_torque":
        rig.to(state)
    sub = rig.stack.bus.subscribe(CONTROL_MODE.name, qos=reliable(1000))

    def boom(_: float) -> None:
        raise RuntimeError("injected mode manager crash")

    rig.mm.tick = boom  # type: ignore[method-assign]
    before = rig.loop.ticks
    rig.ticks(1)
    assert rig.loop.mode_manager_failure == "RuntimeError: injected mode manager crash"
    assert rig.mode_controllers() == [soft]
    failed = [m for m in sub.take() if m.state == "mode_manager_failed"]
    assert len(failed) == 1
    assert failed[0].active_controller == soft
    assert failed[0].last_refusal_reason == rig.loop.mode_manager_failure

    rig.loop.run_for(0.5)
    assert rig.loop.ticks == before + 1 + 250  # still ticking
    assert rig.mode_controllers() == [soft]
    assert not rig.loop.finished
    for intent in ("damp", "load", "start_remote", "quit"):
        result = rig.mm.trigger(intent)
        assert not result.success and "mode manager stopped" in result.message
    rig.press(L1, A)
    assert rig.mode_controllers() == [soft]
    if soft == "damping_controller":
        assert rig.damping_written()


def test_mode_manager_crash_in_on_safety_is_contained_too(rig: Rig) -> None:
    rig.to("locomotion")

    def boom(_: object) -> None:
        raise KeyError("broken safety handler")

    rig.mm.on_safety = boom  # type: ignore[method-assign]
    rig.ticks(3)
    assert "KeyError" in rig.loop.mode_manager_failure
    assert rig.mode_controllers() == ["damping_controller"]


# --------------------------------------------------------------------- quit
def test_quit_on_the_gamepad_ends_the_run(rig: Rig) -> None:
    rig.to("standby")
    rig.joy(BACK)
    assert rig.loop.finished
    assert rig.mm.state == "finished"
    before = rig.loop.ticks
    rig.loop.run_for(5.0)
    assert rig.loop.ticks == before  # returned at once
    assert rig.mode_controllers() == ["damping_controller"]  # the final state's controller


def test_quit_trigger_ends_run_for_early(rig: Rig) -> None:
    rig.to("damping")
    start = rig.loop.ticks

    def quit_later(t: float) -> None:
        if rig.loop.ticks - start == 100:
            assert rig.mm.trigger("quit").success

    rig.loop.after_write.append(quit_later)
    rig.loop.run_for(10.0)
    assert rig.loop.finished
    assert rig.loop.ticks - start == 101
    assert rig.mm.trigger("damp").message == "damp refused: the run has ended"
