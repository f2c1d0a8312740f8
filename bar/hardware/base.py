"""The hardware boundary: a protocol every backend implements, and its state buffers.

The loop calls ``read()`` at the start of every tick and ``write()`` at its end. What a
backend may do beyond that is one small runtime-checkable protocol each, which callers
test with ``isinstance`` (once, not per tick) instead of probing attributes:

* :class:`SimulatedHardware` — ``step(period)``, which the loop calls after ``write`` to
  advance physics in lockstep with the controllers (and the stack picks a simulated clock);
* :class:`HasDiagnostics` — ``diagnostics()``, values for ``/diagnostics``;
* :class:`HasCounters` — ``counters``, events counted while running, printed at exit;
* :class:`HasExitReport` — ``exit_report``, a line about the shutdown, printed at exit;
* :class:`HasBusCounters` — ``bus_counters()``, frame counters per bus for the summary;
* :class:`HasMotorFaults` — ``faults.history``, the motors' fault events, printed once each;
* :class:`HasFirmwareSimulation` — ``sim``, simulated motor firmware (where it runs);
* :class:`WatchesFloatingBase` — a simulated base: support, falls, the summary's ``base``;
* :class:`ExposesMujoco` — MuJoCo's model and data, for ground truth a robot lacks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from bar.hardware.mujoco_base import BaseWatch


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


@runtime_checkable
class HasBusCounters(Protocol):
    """Hardware on buses that counts frames per bus (the summary's ``buses``)."""

    def bus_counters(self) -> dict[str, dict[str, int]]:
        """Bus name → counter name → count."""
        ...


@runtime_checkable
class FaultEventLike(Protocol):
    """One motor fault event: when, which joint and motor, what (read-only)."""

    @property
    def t(self) -> float: ...
    @property
    def joint(self) -> str: ...
    @property
    def motor(self) -> str: ...
    @property
    def message(self) -> str: ...

    def line(self) -> str:
        """The event as one line of text."""
        ...


@runtime_checkable
class FaultLog(Protocol):
    """The motors' fault events, oldest first (appended while running)."""

    history: Sequence[FaultEventLike]


@runtime_checkable
class HasMotorFaults(Protocol):
    """Hardware whose motors report faults."""

    faults: FaultLog


@runtime_checkable
class FirmwareSimulation(Protocol):
    """Simulated motor firmware behind a real driver."""

    placement: str
    """Where it runs (threads, processes on which CPUs); empty until started."""

    @property
    def pids(self) -> dict[str, int]:
        """Process ids of the firmware's processes (empty when it runs in threads)."""
        ...


@runtime_checkable
class HasFirmwareSimulation(Protocol):
    """A driver that may talk to simulated firmware (``sim`` is None on real motors)."""

    sim: FirmwareSimulation | None


@runtime_checkable
class WatchesFloatingBase(Protocol):
    """A simulation that watches its base: a support to release, falls, the ``base`` summary."""

    base: BaseWatch | None
    """The floating base's watch; None for a fixed base."""

    @property
    def diverged(self) -> str:
        """Why the simulation cannot go on (unstable, an unexpected fall), or ``""``."""
        ...

    def release_support(self, t: float, by: str) -> str:
        """Let go of the base's support (once); what happened."""
        ...

    def expect_fall(self, t: float) -> str:
        """From ``t`` on, a fall is expected (script ``T:expect_fall``); what happened."""
        ...

    def base_summary(self) -> dict[str, object] | None:
        """The run summary's ``base`` object (floating bases only)."""
        ...


@runtime_checkable
class ExposesMujoco(Protocol):
    """A MuJoCo simulation's model and data, for ground truth a real robot does not have."""

    model: Any
    data: Any
    base_body: str
    floating: bool

