"""The hardware boundary: a protocol every backend implements, and its state buffers.

The loop calls ``read()`` at the start of every tick and ``write()`` at its end. What a
backend may do beyond that is one small runtime-checkable protocol each, which callers
test with ``isinstance`` (once, not per tick) instead of probing attributes:

* :class:`SimulatedHardware` — ``step(period)``, which the loop calls after ``write`` to
  advance physics in lockstep with the controllers (and the stack picks a simulated clock);
* :class:`HasDiagnostics` — ``diagnostics()``, values for ``/diagnostics``;
* :class:`HasCounters` — ``counters``, events counted while running, printed at exit;
* :class:`HasExitReport` — ``exit_report``, a line about the shutdown, printed at exit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray


@dataclass(slots=True)
class HardwareState:
    """What a backend measured, in preallocated arrays (robot joint order)."""

    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    effort: NDArray[np.float64]
    imu_orientation: NDArray[np.float64] = field(
        default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0])
    )
    """Base orientation quaternion (w, x, y, z) in the world frame."""
    imu_angular_velocity: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    imu_linear_acceleration: NDArray[np.float64] = field(
        default_factory=lambda: np.array([0.0, 0.0, 9.81])
    )
    has_imu: bool = True
    last_update: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    """Per joint, the time (control clock, s) its state was last refreshed."""
    motor_fault: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """Per joint, whether the motor reports a fault (where the hardware can tell)."""
    motor_fault_message: list[str] = field(default_factory=list)
    stacked: NDArray[np.float64] | None = None
    """(3, n) array whose rows are position, velocity, effort, when they are its views: the
    loop then copies all three into the state table at once. Write the arrays in place."""

    @classmethod
    def zeros(cls, n: int) -> HardwareState:
        """Buffers for ``n`` joints (position, velocity, effort as rows of ``stacked``)."""
        stacked = np.zeros((3, n))
        return cls(
            position=stacked[0],
            velocity=stacked[1],
            effort=stacked[2],
            last_update=np.zeros(n),
            motor_fault=np.zeros(n, dtype=bool),
            motor_fault_message=[""] * n,
            stacked=stacked,
        )


@runtime_checkable
class Hardware(Protocol):
    """A robot's motors and sensors, seen from the control loop."""

    joint_names: Sequence[str]
    state: HardwareState

    def start(self) -> None:
        """Open devices, enable motors; raise :class:`~bar.errors.HardwareError` if not."""

    def read(self, time: float) -> None:
        """Refresh ``state``."""

    def write(self, commands: NDArray[np.float64], time: float) -> None:
        """Send one MIT command per joint (rows: joints; columns: COMMAND_INTERFACES)."""

    def stop(self) -> None:
        """Put every motor in a safe, passive state and close devices. Idempotent."""


@runtime_checkable
class SimulatedHardware(Hardware, Protocol):
    """Hardware whose time the loop advances."""

    def step(self, period: float) -> None:
        """Advance physics by ``period`` seconds under the last written commands."""


@runtime_checkable
class HasDiagnostics(Protocol):
    """Hardware that reports values for ``/diagnostics`` (published once a second)."""

    def diagnostics(self) -> dict[str, float]:
        """Name → value, e.g. frame counters and the motors' temperatures."""
        ...


@runtime_checkable
class EventCounts(Protocol):
    """Events a backend counted while running."""

    def as_dict(self) -> dict[str, int]:
        """Name → count."""
        ...


@runtime_checkable
class HasCounters(Protocol):
    """Hardware that counts events (frames sent, errors) and says so at exit."""

    counters: EventCounts


@runtime_checkable
class HasExitReport(Protocol):
    """Hardware with a line to print about its shutdown (empty: nothing to say)."""

    exit_report: str
