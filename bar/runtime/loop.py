"""The control loop: one tick = read → safety → mode manager → controllers → write.

In simulation the loop steps the hardware's physics by one period after ``write`` and
advances the simulated clock, so runs are deterministic and as fast as the CPU allows.

The mode manager runs inside a supervisor: if an exception escapes it, the loop logs and
reports the failure, switches the robot to a soft controller (damping, else zero torque,
else every mode controller off so the joints go limp) and keeps running without it. A
stiff controller is never left running unattended.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import numpy as np

from bar.control import EFFORT, POSITION, VELOCITY, FallbackEvent, Strictness
from bar.msgs import ControlMode, Header, Imu
from bar.runtime.clock import SimClock
from bar.runtime.stack import Stack, activate_startup_controllers
from bar.topics import CONTROL_MODE, IMU

log = logging.getLogger(__name__)

TickHook = Callable[[float], None]


class ControlLoop:
    """Ticks one :class:`Stack` at its controller manager's rate."""

    def __init__(self, stack: Stack) -> None:
        self.stack = stack
        self.period = 1.0 / stack.update_rate
        self.ticks = 0
        self.before_update: list[TickHook] = []
        """Called after the mode manager and before the controllers, with the tick's time."""
        self.after_write: list[TickHook] = []
        self.fallbacks: list[FallbackEvent] = []
        self.mode_manager_failure: str = ""
        """Why the mode manager was stopped (empty while it runs)."""
        self._imu_pub = stack.bus.publisher(IMU.name, IMU.qos)
        self._failure_pub = stack.bus.publisher(CONTROL_MODE.name, CONTROL_MODE.qos)
        self._states = stack.manager.table.states
        self._started = False
        self._simulated = hasattr(stack.hardware, "step")
        from bar.policy.base_state import sim_base_state_hook

        # A simulated floating base publishes its velocity for policy terms that observe it.
        self._base_state = sim_base_state_hook(stack.bus, stack.hardware)

    @property
    def finished(self) -> bool:
        """Whether the operator asked to quit."""
        return self.stack.mode_manager.quit_requested and not self.mode_manager_failure

    def start(self) -> None:
        """Start the hardware, read it once, and activate the startup controllers."""
        self.stack.hardware.start()
        self._read(self.stack.clock.now())
        activate_startup_controllers(self.stack)
        self._started = True

    def _read(self, t: float) -> None:
        hw = self.stack.hardware
        hw.read(t)
        s = hw.state
        states = self._states
        stacked = s.stacked
        if stacked is not None and all(
            a.base is s.stacked for a in (s.position, s.velocity, s.effort)
        ):
            np.copyto(states, stacked.T)
        else:
            states[:, POSITION] = s.position
            states[:, VELOCITY] = s.velocity
            states[:, EFFORT] = s.effort
        if s.has_imu and self._imu_pub.has_subscribers:
            self._imu_pub.publish(
                Imu(Header(t), s.imu_orientation.copy(), s.imu_angular_velocity.copy(),
                    s.imu_linear_acceleration.copy())
            )
        if self._base_state is not None:
            self._base_state(t)

    def tick(self) -> None:
        """One control cycle."""
        if not self._started:
            self.start()
        stack = self.stack
        manager = stack.manager
        t = stack.clock.now()
        self._read(t)
        status = stack.safety.check(t, stack.hardware.state, manager.commands_finite)
        self._supervised(stack.mode_manager.on_safety, status)
        self._supervised(stack.mode_manager.tick, t)
        for hook in self.before_update:
            hook(t)
        events = manager.update(t, self.period)
        if events:
            self.fallbacks += events
            self._supervised(stack.mode_manager.on_fallback, events)
        stack.hardware.write(manager.table.commands, t)
        for hook in self.after_write:
            hook(t)
        if self._simulated:
            stack.hardware.step(self.period)  # type: ignore[attr-defined]
            clock = stack.clock
            if isinstance(clock, SimClock):
                clock.advance(self.period)
        self.ticks += 1

    def _supervised(self, call: Callable[[Any], None], arg: Any) -> None:
        if self.mode_manager_failure:
            return
        try:
            call(arg)
        except Exception as exc:
            self._contain(exc)

    def _contain(self, exc: Exception) -> None:
        """The mode manager died: go soft, report, carry on without it."""
        self.mode_manager_failure = f"{type(exc).__name__}: {exc}"
        log.critical("mode manager failed (%s); the loop continues on a soft controller",
                     self.mode_manager_failure, exc_info=exc)
        try:
            self.stack.mode_manager.halt(self.mode_manager_failure)
        except Exception:  # the node is broken; going soft below matters more
            log.exception("could not halt the mode manager")
        manager = self.stack.manager
        active = [c for c in manager.active_controllers() if manager.holds_commands(c)]
        soft = self.stack.soft_controllers
        landed = ""
        if len(active) == 1 and active[0] in soft:
            landed = active[0]
        for candidate in soft:
            if landed:
                break
            result = manager.switch_controller(
                activate=[candidate], deactivate=[c for c in active if c != candidate],
                strictness=Strictness.STRICT,
            )
            if result.ok:
                landed = candidate
        if not landed:
            manager.switch_controller(deactivate=active, strictness=Strictness.BEST_EFFORT)
            landed = "(none: joints limp)"
        t = self.stack.clock.now()
        self._failure_pub.publish(
            ControlMode(Header(t), "mode_manager_failed", landed, 0.0, "",
                        self.mode_manager_failure)
        )

    def run_for(self, seconds: float) -> None:
        """Tick for ``seconds`` of control time, or until quit."""
        for _ in range(round(seconds * self.stack.update_rate)):
            if self.finished:
                return
            self.tick()

    def run_until(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Tick until ``predicate()`` holds or ``timeout`` seconds pass; return whether it held."""
        for _ in range(round(timeout * self.stack.update_rate)):
            if predicate() or self.finished:
                break
            self.tick()
        return predicate()

    def stop(self) -> None:
        """Deactivate controllers and stop the hardware (idempotent)."""
        self.stack.manager.shutdown()
        self.stack.hardware.write(np.zeros_like(self.stack.manager.table.commands), 0.0)
        self.stack.hardware.stop()
