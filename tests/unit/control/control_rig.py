"""The four-joint test robot of the control tests: joints, limits, a clock, small helpers.

Limits differ per joint and per column so a clamp to the wrong bound shows; ``j2``'s
position range excludes 0, so a zeroed row is clamped up to its lower bound.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bar.control import (
    ControllerInterface,
    ControllerManager,
    FallbackEvent,
    JointLimits,
    ReturnType,
)

JOINTS: tuple[str, ...] = ("j0", "j1", "j2", "j3")
N = len(JOINTS)
UPDATE_RATE = 500.0
PERIOD = 1.0 / UPDATE_RATE

LIMITS: list[JointLimits] = [
    JointLimits("j0", -1.0, 1.0, velocity_max=5.0, effort_max=10.0,
                stiffness_max=100.0, damping_max=5.0),
    JointLimits("j1", -2.0, 0.5, velocity_max=6.0, effort_max=20.0,
                stiffness_max=150.0, damping_max=6.0),
    JointLimits("j2", 0.25, 3.0, velocity_max=7.0, effort_max=30.0,
                stiffness_max=200.0, damping_max=7.0),
    JointLimits("j3", -0.5, 0.5, velocity_max=8.0, effort_max=40.0,
                stiffness_max=250.0, damping_max=8.0),
]


def bounds() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(lower, upper), joints × 5 command interfaces, written out from LIMITS by hand."""
    lower = np.array([[lim.position_min, -lim.velocity_max, -lim.effort_max, 0.0, 0.0]
                      for lim in LIMITS])
    upper = np.array([[lim.position_max, lim.velocity_max, lim.effort_max,
                       lim.stiffness_max, lim.damping_max] for lim in LIMITS])
    return lower, upper


def zero_command_after_clamp() -> NDArray[np.float64]:
    """What an all-zero command table looks like after the limiter (j2's position → 0.25)."""
    lower, upper = bounds()
    return np.clip(np.zeros((N, 5)), lower, upper)


class Clock:
    """A settable clock for the manager."""

    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


def add(
    cm: ControllerManager,
    name: str,
    type_name: str = "test/Recording",
    fallbacks: Sequence[str] = (),
    configure: bool = True,
    update_rate: float = 0.0,
    **params: Any,
) -> ControllerInterface:
    """Load ``name`` (joints default to every joint) and, unless told not to, configure it."""
    params.setdefault("joints", list(JOINTS))
    ctrl = cm.load_controller(name, type_name, params, fallbacks, update_rate)
    if configure:
        assert cm.configure_controller(name) is ReturnType.OK
    return ctrl


def states_of(cm: ControllerManager) -> dict[str, str]:
    """Lifecycle state of every controller, by name."""
    return {info.name: info.state.value for info in cm.list_controllers()}


def step(cm: ControllerManager, clock: Clock, cycles: int = 1) -> list[FallbackEvent]:
    """Run ``cycles`` manager cycles at the control period; return every fallback event."""
    events: list[FallbackEvent] = []
    for _ in range(cycles):
        events += cm.update(clock.t, PERIOD)
        clock.t += PERIOD
    return events
