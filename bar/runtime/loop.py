"""The control loop: one tick = read → safety → mode manager → controllers → write.

In simulation the loop steps the hardware's physics by one period after ``write`` and
advances the simulated clock, so runs are deterministic and as fast as the CPU allows.

One tick, top to bottom (:meth:`ControlLoop.tick`):

1. ``hardware.read(t)``, then ``manager.read(hardware.state)`` copies the measurement into
   the controller manager's state table (and the IMU goes out on ``/imu/data``);
2. the safety monitor checks the measurement and last cycle's commands;
3. the mode manager (supervised) takes the safety status, then its own tick;
4. the ``before_update`` hooks, then ``manager.update()`` runs the controllers (with
   fallbacks, which the mode manager mirrors);
5. ``hardware.write(commands)``, the ``after_write`` hooks, and in simulation one physics
   step and the clock.

The mode manager runs inside a supervisor: if an exception escapes it, the loop logs and
reports the failure, has the controller manager go soft
(:meth:`~bar.control.ControllerManager.go_soft`: the chart's error-state controller, else
its initial state's, else every mode controller off so the joints go limp) and keeps
running without it. A stiff controller is never left running unattended.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import numpy as np

from bar.control import FallbackEvent
from bar.hardware.base import SimulatedHardware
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
        self._read_time = 0.0
        if stack.hardware.state.has_imu:
            # Built only while someone reads it; a controller that starts reading (an
            # activated policy) is handed the current one at once (bar.transport.bus).
            stack.bus.provide(IMU.name, self._imu_message)
        self._failure_pub = stack.bus.publisher(CONTROL_MODE.name, CONTROL_MODE.qos)
        self._states = stack.manager.table.states
        self._started = False
        self._sim_clock = stack.clock if isinstance(stack.clock, SimClock) else None
        hardware = stack.hardware
        self._sim: SimulatedHardware | None = (
            hardware if isinstance(hardware, SimulatedHardware) else None
        )
        from bar.hardware.mujoco_base_state import sim_base_state_hook  # imports MuJoCo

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
        self._read_time = t
        s = hw.state
        self.stack.manager.read(s)
        if s.has_imu and self._imu_pub.has_readers:
            self._imu_pub.publish(self._imu_message())
        if self._base_state is not None:
            self._base_state(t)

    def _imu_message(self) -> Imu:
        """The IMU as last read (copies: a message is never changed after it is sent)."""
        s = self.stack.hardware.state
        return Imu(Header(self._read_time), s.imu_orientation.copy(),
                   s.imu_angular_velocity.copy(), s.imu_linear_acceleration.copy())

    def tick(self) -> None:
        """One control cycle."""
        if not self._started:
            self.start()
        stack = self.stack
        manager = stack.manager
        t = stack.clock.now()
        self._read(t)
        status = stack.safety.check(t, stack.hardware.state, manager.commands_finite)
        if not self.mode_manager_failure:  # _supervised, both calls in one try
            mode_manager = stack.mode_manager
            try:
                mode_manager.on_safety(status)
                mode_manager.tick(t)
            except Exception as exc:
                self._contain(exc)
        for hook in self.before_update:
            hook(t)
        events = manager.update(t, self.period)
        if events:
            self.fallbacks += events
            self._supervised(stack.mode_manager.on_fallback, events)
        stack.hardware.write(manager.table.commands, t)
        for hook in self.after_write:
            hook(t)
        if self._sim is not None:
            self._sim.step(self.period)
            if self._sim_clock is not None:
                self._sim_clock.advance(self.period)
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
        landed = self.stack.manager.go_soft(
            f"mode manager failed: {self.mode_manager_failure}", self.stack.soft_controllers
        ) or "(none: joints limp)"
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
