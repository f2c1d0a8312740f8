"""Messages exchanged between the parts of the stack.

Plain ``@dataclass(slots=True)`` types with numpy arrays inside, mirroring the seed's
``sensor_msgs``/``bar_msgs`` types. They carry no validation: whoever receives a message
from outside the process checks it (see ``RemotePolicyController``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def _empty() -> FloatArray:
    return np.zeros(0)


@dataclass(slots=True)
class Header:
    """Stamp (seconds, on the publisher's clock) and frame of a message."""

    stamp: float = 0.0
    frame_id: str = ""


@dataclass(slots=True)
class JointState:
    """Measured joint positions (rad), velocities (rad/s) and efforts (N m), by name."""

    header: Header = field(default_factory=Header)
    name: list[str] = field(default_factory=list)
    position: FloatArray = field(default_factory=_empty)
    velocity: FloatArray = field(default_factory=_empty)
    effort: FloatArray = field(default_factory=_empty)


@dataclass(slots=True)
class Imu:
    """Base orientation (quaternion w, x, y, z), angular velocity (rad/s), acceleration (m/s²)."""

    header: Header = field(default_factory=Header)
    orientation: FloatArray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))
    angular_velocity: FloatArray = field(default_factory=lambda: np.zeros(3))
    linear_acceleration: FloatArray = field(default_factory=lambda: np.array([0.0, 0.0, 9.81]))


@dataclass(slots=True)
class Joy:
    """A gamepad sample: axes in [-1, 1] and buttons 0/1, Xbox layout indices."""

    header: Header = field(default_factory=Header)
    axes: list[float] = field(default_factory=list)
    buttons: list[int] = field(default_factory=list)


@dataclass(slots=True)
class Twist:
    """A velocity command for the base: linear (m/s) and angular (rad/s) x, y, z."""

    header: Header = field(default_factory=Header)
    linear: FloatArray = field(default_factory=lambda: np.zeros(3))
    angular: FloatArray = field(default_factory=lambda: np.zeros(3))


@dataclass(slots=True)
class MITCommand:
    """One MIT-mode command per joint, in ``joint_names`` order.

    tau = stiffness * (position - q) + damping * (velocity - dq) + effort
    """

    header: Header = field(default_factory=Header)
    joint_names: list[str] = field(default_factory=list)
    position: FloatArray = field(default_factory=_empty)
    velocity: FloatArray = field(default_factory=_empty)
    effort: FloatArray = field(default_factory=_empty)
    stiffness: FloatArray = field(default_factory=_empty)
    damping: FloatArray = field(default_factory=_empty)


@dataclass(slots=True)
class StandbyState:
    """Progress of the standby controller's pose sequence.

    ``segment`` is the index of the pose segment being played; ``progress`` is the fraction
    of the whole sequence done, in [0, 1]; ``is_finished`` turns true once the last pose
    is reached and stays true until the next activation.
    """

    header: Header = field(default_factory=Header)
    is_finished: bool = False
    segment: int = 0
    progress: float = 0.0


class FaultKind(StrEnum):
    """What a safety fault is about."""

    POSITION_LIMIT = "position_limit"
    VELOCITY_LIMIT = "velocity_limit"
    EFFORT_LIMIT = "effort_limit"
    TILT = "tilt"
    STALE_STATE = "stale_state"
    NON_FINITE = "non_finite"
    MOTOR_FAULT = "motor_fault"
    INJECTED = "injected"


@dataclass(slots=True, frozen=True)
class Fault:
    """One detected fault: its kind, the joint (empty for whole-robot faults), the value."""

    kind: FaultKind
    joint: str = ""
    value: float = float("nan")
    limit: float = float("nan")

    def __str__(self) -> str:
        subject = f" on {self.joint}" if self.joint else ""
        return f"{self.kind.value}{subject}: {self.value:.4g} (limit {self.limit:.4g})"


@dataclass(slots=True)
class SafetyStatus:
    """The safety monitor's verdict: ok, the faults found, and a one-line message."""

    header: Header = field(default_factory=Header)
    ok: bool = True
    faults: list[Fault] = field(default_factory=list)
    message: str = ""


@dataclass(slots=True)
class ControlMode:
    """Telemetry of the mode manager, published at ``tick_rate_hz``."""

    header: Header = field(default_factory=Header)
    state: str = ""
    active_controller: str = ""
    time_in_state: float = 0.0
    last_refused_intent: str = ""
    last_refusal_reason: str = ""
