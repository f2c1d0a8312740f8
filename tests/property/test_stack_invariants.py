"""The whole stack on mock hardware under random operator sessions, faults and failures.

A hypothesis ``RuleBasedStateMachine`` drives joy presses (single buttons, combos, held
buttons), trigger calls, safety faults and clears, controller errors and exceptions in
``update()``, malformed and stale remote commands, mode-manager crashes and the passage of
time, and checks after every step:

* exactly one mode controller is active, and the joint-state broadcaster is;
* the chart's state names the controller that is really active (while the mode manager runs);
* no command interface is claimed twice;
* remote and locomotion are entered only from standby, after standby finished;
* a safety fault has the robot on a soft controller within two control ticks;
* every command that reached the hardware is finite and inside the limits.

Zero torque is never made to fail: it is the bottom of every fallback chain.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hypothesis import event, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, precondition, rule

from bar.control import ControllerRegistry, ReturnType
from bar.controllers import BUILTIN_CONTROLLERS
from bar.hardware import MockHardware, MockHardwareSpec
from bar.modes.checks import soft_states
from bar.msgs import Header, Joy, MITCommand
from bar.runtime import ControlLoop, build_stack
from bar.validation import controller_kinds, validate_path

ROOT = Path(__file__).resolve().parents[2]
REPORT = validate_path(ROOT / "configs/bar_lite.yaml")
assert REPORT.loaded is not None and REPORT.chart is not None, REPORT.problems
LOADED, CHART = REPORT.loaded, REPORT.chart
FAILABLE = ("damping_controller", "standby_controller", "rl_policy_controller",
            "remote_policy_controller")
POLICY_STATES = {"remote", "locomotion"}
BUTTONS = 11
QUIT_BUTTON = 6
LATE_STEP = 25


def faultable(cls: type) -> type:
    """A subclass whose next ``update()`` can be told to return ERROR or to raise."""

    class Faultable(cls):  # type: ignore[misc, valid-type]
        fail_next: str = ""

        def update(self, time: float, period: float) -> ReturnType:
            mode, self.fail_next = self.fail_next, ""
            if mode == "error":
                return ReturnType.ERROR
            if mode == "raise":
                raise RuntimeError("injected failure in update()")
            return super().update(time, period)

    Faultable.__name__ = f"Faultable{cls.__name__}"
    return Faultable


def faultable_registry() -> ControllerRegistry:
    registry = ControllerRegistry()
    for name, cls in BUILTIN_CONTROLLERS.items():
        registry.register(name, faultable(cls))
    return registry


class StackSession(RuleBasedStateMachine):
    """One operator session on a fresh stack."""

    @initialize()
    def bring_up(self) -> None:
        robot = LOADED.robot
        self.hw = MockHardware(MockHardwareSpec(), robot.joint_names,
                               [j.effort_limit for j in robot.joints])
        self.stack = build_stack(LOADED, hardware=self.hw, registry=faultable_registry(),
                                 chart=CHART)
        self.loop = ControlLoop(self.stack)
        self.loop.start()
        self.mm = self.stack.mode_manager
        self.cm = self.stack.manager
        types = {n: s.type for n, s in LOADED.config.controller_manager.controllers.items()}
        self.soft = {CHART.controller_of(s) for s in soft_states(CHART, controller_kinds(types))}
        self.joy_pub = self.stack.bus.publisher("/joy")
        self.cmd_pub = self.stack.bus.publisher("/remote_policy_controller/command")
        self.held: set[int] = set()
        self.fault_tick: int | None = None
        self.checked_transitions = 0
        self.steps = 0
        limiter = self.cm.limiter
        self.lower, self.upper = limiter.lower, limiter.upper

    # ------------------------------------------------------------------ time
    def _ticks(self, n: int) -> None:
        for _ in range(n):
            self.loop.tick()
            self._check_fault_latency()
            self._check_commands()

    @rule(n=st.integers(min_value=1, max_value=60))
    def let_time_pass(self, n: int) -> None:
        self._ticks(n)

    @precondition(lambda self: self.cm.controller("standby_controller").lifecycle_state.value
                  == "active")
    @rule()
    def standby_runs_to_the_end(self) -> None:
        self.wait_for_standby_to_finish()

    def wait_for_standby_to_finish(self) -> None:
        standby = self.cm.controller("standby_controller")
        for _ in range(int(4.5 * self.stack.update_rate)):
            if standby.is_finished or standby.lifecycle_state.value != "active":
                break
            self._ticks(1)
        self._ticks(30)  # a mode-manager tick sees the latched state

    # ------------------------------------------------------------------ input
    def _publish_joy(self) -> None:
        buttons = [1 if i in self.held else 0 for i in range(BUTTONS)]
        self.joy_pub.publish(Joy(Header(self.stack.clock.now()), [0.0] * 8, buttons))
        self._ticks(12)  # longer than one 50 Hz mode-manager period at 500 Hz

    def _late(self) -> bool:
        """Session-ending events (quit, crashes) only late, so sessions get deep."""
        return self.steps >= LATE_STEP

    @rule(button=st.integers(min_value=0, max_value=BUTTONS - 1))
    def press_and_release(self, button: int) -> None:
        if button == QUIT_BUTTON and not self._late():
            button = QUIT_BUTTON + 1
        self.held.add(button)
        self._publish_joy()
        self.held.discard(button)
        self._publish_joy()

    @rule(combo=st.sampled_from([(4, 0), (4, 1), (5, 0), (5, 1), (0, 4), (1, 5)]))
    def press_combo(self, combo: tuple[int, int]) -> None:
        for b in combo:
            self.held.add(b)
            self._publish_joy()
        for b in combo:
            self.held.discard(b)
        self._publish_joy()

    @rule(button=st.integers(min_value=0, max_value=BUTTONS - 1), down=st.booleans())
    def hold_or_release(self, button: int, down: bool) -> None:
        (self.held.add if down else self.held.discard)(button)
        self._publish_joy()

    @rule(intent=st.sampled_from(["damp", "load", "start_remote", "start_locomotion", "quit",
                                  "jump"]))
    def call_trigger(self, intent: str) -> None:
        if intent == "quit" and not self._late():
            intent = "load"
        result = self.mm.trigger(intent)
        assert result.message, "a trigger always says what happened"
        if intent == "jump":
            assert not result.success
        self._ticks(2)

    @rule(kind=st.sampled_from(["good", "wrong_order", "short", "nan"]))
    def remote_command(self, kind: str) -> None:
        names = list(LOADED.robot.joint_names)
        n = len(names)
        arrays = [np.zeros(n), np.zeros(n), np.zeros(n), np.full(n, 20.0), np.full(n, 1.0)]
        if kind == "wrong_order":
            names = names[::-1]
        elif kind == "short":
            arrays[0] = np.zeros(n - 1)
        elif kind == "nan":
            arrays[0] = np.full(n, np.nan)
        self.cmd_pub.publish(MITCommand(Header(0.0), names, *arrays))
        self._ticks(3)

    # ----------------------------------------------------------------- faults
    @rule(kind=st.sampled_from(["position", "tilt", "motor", "stale", "nan", "injected"]))
    def safety_fault(self, kind: str) -> None:
        if kind == "position":
            self.hw.q[3] = 10.0
        elif kind == "tilt":
            self.hw.imu_orientation[:] = [np.cos(0.6), np.sin(0.6), 0.0, 0.0]
        elif kind == "motor":
            self.hw.motor_fault[5] = True
        elif kind == "stale":
            self.hw.silent = True
        elif kind == "nan":
            self.hw.q[7] = np.nan
        else:
            self.stack.safety.inject("operator_estop")
        if self.fault_tick is None:
            self.fault_tick = self.loop.ticks
        self._ticks(3)

    @rule()
    def clear_faults(self) -> None:
        self.hw.q[:] = np.clip(np.nan_to_num(self.hw.q), -0.05, 0.05)
        self.hw.dq[:] = 0.0
        self.hw.imu_orientation[:] = [1.0, 0.0, 0.0, 0.0]
        self.hw.motor_fault[:] = False
        self.hw.silent = False
        self.stack.safety.clear_injected()
        self._ticks(3)
        if self.stack.safety.status.ok:
            self.fault_tick = None

    @rule(name=st.sampled_from(FAILABLE), mode=st.sampled_from(["error", "raise"]))
    def controller_fails(self, name: str, mode: str) -> None:
        self.cm.controller(name).fail_next = mode
        self._ticks(2)

    @rule(remote=st.booleans())
    def operator_goes_deeper(self, remote: bool) -> None:
        """What an operator does next in the usual session, to reach the policy states."""
        state = self.mm.state
        if state == "zero_torque":
            self.mm.trigger("damp")
        elif state == "damping":
            self.mm.trigger("load")
        elif state == "standby":
            self.wait_for_standby_to_finish()
            self.mm.trigger("start_remote" if remote else "start_locomotion")
        self._ticks(5)

    @precondition(lambda self: self.steps >= LATE_STEP)
    @rule()
    def mode_manager_crashes(self) -> None:
        def boom(_: float) -> None:
            raise RuntimeError("injected mode manager crash")

        self.mm.tick = boom  # type: ignore[method-assign]
        self._ticks(2)
        assert self.loop.mode_manager_failure

    # ------------------------------------------------------------- invariants
    def _mode_controllers(self) -> list[str]:
        return [c for c in self.cm.active_controllers() if self.cm.holds_commands(c)]

    def _check_fault_latency(self) -> None:
        if self.fault_tick is None or self.stack.safety.status.ok:
            return
        if self.loop.ticks - self.fault_tick >= 2:
            active = self._mode_controllers()
            assert active and active[0] in self.soft, (
                f"fault at tick {self.fault_tick}, now {self.loop.ticks}: {active} active")

    def _check_commands(self) -> None:
        sent = self.hw.commands
        assert np.isfinite(sent).all(), sent
        assert (sent >= self.lower - 1e-12).all() and (sent <= self.upper + 1e-12).all()

    @invariant()
    def one_mode_controller_and_the_broadcaster(self) -> None:
        if not hasattr(self, "cm"):
            return
        self.steps += 1
        event(f"state {self.mm.state}")
        assert len(self._mode_controllers()) == 1, self.cm.active_controllers()
        assert "joint_state_broadcaster" in self.cm.active_controllers()

    @invariant()
    def chart_names_the_active_controller(self) -> None:
        if not hasattr(self, "cm") or self.loop.mode_manager_failure:
            return
        if self.mm.chart.is_terminated:
            return
        assert [self.mm.chart.controller] == self._mode_controllers(), (
            self.mm.state, self._mode_controllers())

    @invariant()
    def robot_is_soft_after_a_mode_manager_crash(self) -> None:
        if hasattr(self, "cm") and self.loop.mode_manager_failure:
            assert self._mode_controllers()[0] in self.soft

    @invariant()
    def no_interface_claimed_twice(self) -> None:
        if not hasattr(self, "cm"):
            return
        held = np.zeros(self.cm.table.commands.shape, dtype=int)
        for entry in self.cm._entries.values():
            if entry.controller.lifecycle_state.value == "active":
                held += entry.command_mask
        assert held.max() <= 1

    @invariant()
    def policy_states_only_after_standby_finished(self) -> None:
        if not hasattr(self, "cm"):
            return
        for record in self.mm.transitions[self.checked_transitions:]:
            if record.target in POLICY_STATES:
                assert record.source == "standby", record
                assert self.cm.controller("standby_controller").is_finished, record
        self.checked_transitions = len(self.mm.transitions)


StackSession.TestCase.settings = settings(
    settings.get_profile(settings._current_profile or "ci"),
    max_examples=150,
    stateful_step_count=50,
)
test_stack_invariants = StackSession.TestCase
