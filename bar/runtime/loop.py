"""The control loop: read → safety/mode hooks → controller manager → write, every tick.

In simulation the loop steps the hardware's physics by one period after ``write`` and
advances the simulated clock, so runs are deterministic and as fast as the CPU allows.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from bar.control import EFFORT, POSITION, VELOCITY, FallbackEvent
from bar.msgs import Header, Imu
from bar.runtime.clock import SimClock
from bar.runtime.stack import Stack, activate_startup_controllers
from bar.transport import reliable

IMU_TOPIC = "/imu/data"

TickHook = Callable[[float], None]


class ControlLoop:
    """Ticks one :class:`Stack` at its controller manager's rate."""

    def __init__(self, stack: Stack) -> None:
        self.stack = stack
        self.period = 1.0 / stack.update_rate
        self.ticks = 0
        self.before_update: list[TickHook] = []
        """Called after ``read`` and before the controllers, with the tick's time."""
        self.after_write: list[TickHook] = []
        self.fallbacks: list[FallbackEvent] = []
        self._imu_pub = stack.bus.publisher(IMU_TOPIC, reliable(1))
        self._states = stack.manager.table.states
        self._started = False
        self._simulated = hasattr(stack.hardware, "step")

    def start(self) -> None:
        """Start the hardware, read it once, and activate the startup controllers."""
        hw = self.stack.hardware
        hw.start()
        self._read(self.stack.clock.now())
        activate_startup_controllers(self.stack)
        self._started = True

    def _read(self, t: float) -> None:
        hw = self.stack.hardware
        hw.read(t)
        s = hw.state
        states = self._states
        states[:, POSITION] = s.position
        states[:, VELOCITY] = s.velocity
        states[:, EFFORT] = s.effort
        if s.has_imu and self._imu_pub.has_subscribers:
            self._imu_pub.publish(
                Imu(Header(t), s.imu_orientation.copy(), s.imu_angular_velocity.copy(),
                    s.imu_linear_acceleration.copy())
            )

    def tick(self) -> None:
        """One control cycle."""
        if not self._started:
            self.start()
        stack = self.stack
        t = stack.clock.now()
        self._read(t)
        for hook in self.before_update:
            hook(t)
        events = stack.manager.update(t, self.period)
        if events:
            self.fallbacks += events
        stack.hardware.write(stack.manager.table.commands, t)
        for hook in self.after_write:
            hook(t)
        if self._simulated:
            stack.hardware.step(self.period)  # type: ignore[attr-defined]
            clock = stack.clock
            if isinstance(clock, SimClock):
                clock.advance(self.period)
        self.ticks += 1

    def run_for(self, seconds: float) -> None:
        """Tick for ``seconds`` of control time."""
        for _ in range(int(round(seconds * self.stack.update_rate))):
            self.tick()

    def run_until(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Tick until ``predicate()`` holds or ``timeout`` seconds pass; return whether it held."""
        for _ in range(int(round(timeout * self.stack.update_rate))):
            if predicate():
                return True
            self.tick()
        return predicate()

    def stop(self) -> None:
        """Deactivate controllers and stop the hardware (idempotent)."""
        self.stack.manager.shutdown()
        self.stack.hardware.write(np.zeros_like(self.stack.manager.table.commands), 0.0)
        self.stack.hardware.stop()
