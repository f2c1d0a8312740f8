"""A small robot driven through the real ControllerManager, for the controller tests.

``rig`` is a four-joint robot with generous limits (so the manager's clamp never hides a
controller's output), an in-process :class:`~bar.transport.Bus`, and a plain time variable
``rig.t`` that is the manager's clock. Tests load controllers by type name through
:func:`bar.controllers.default_registry`, set the measured state in
``manager.table.states`` and read what would go to hardware from ``manager.table.commands``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray

from bar.control import (
    ControllerInterface,
    ControllerManager,
    FallbackEvent,
    JointLimits,
    ReturnType,
    Strictness,
)
from bar.controllers import default_registry
from bar.transport import Bus

JOINTS: tuple[str, ...] = ("hip_pitch", "knee", "shoulder_roll", "elbow")
N = len(JOINTS)
UPDATE_RATE = 500.0
PERIOD = 1.0 / UPDATE_RATE

# Wide enough that nothing a test writes is clamped.
LIMITS = [
    JointLimits(
        name,
        position_min=-3.0,
        position_max=3.0,
        velocity_max=30.0,
        effort_max=100.0,
        stiffness_max=500.0,
        damping_max=50.0,
    )
    for name in JOINTS
]


class Rig:
    """A controller manager for :data:`JOINTS` with a bus and a settable clock."""

    def __init__(self, limits: Sequence[JointLimits] = LIMITS, bus: Bus | None = None) -> None:
        self.t = 0.0
        self.bus = bus or Bus()
        self.manager = ControllerManager(
            limits, UPDATE_RATE, self.bus, self.now, default_registry()
        )

    def now(self) -> float:
        """The manager's clock: whatever the test set ``t`` to."""
        return self.t

    def add(
        self,
        name: str,
        type_name: str,
        params: Mapping[str, Any],
        fallback_controllers: Sequence[str] = (),
    ) -> Any:
        """Load and configure a controller; fail the test if configuring fails."""
        controller = self.manager.load_controller(name, type_name, params, fallback_controllers)
        assert self.manager.configure_controller(name) is ReturnType.OK
        return controller

    def switch(self, activate: Sequence[str] = (), deactivate: Sequence[str] = ()) -> None:
        """Switch strictly; fail the test with the manager's reason if refused."""
        result = self.manager.switch_controller(
            activate=list(activate), deactivate=list(deactivate), strictness=Strictness.STRICT
        )
        assert result.ok, result.message

    def set_state(
        self,
        position: Sequence[float] | None = None,
        velocity: Sequence[float] | None = None,
        effort: Sequence[float] | None = None,
    ) -> None:
        """Write the measured joint state (robot order) the next update will read."""
        states = self.manager.table.states
        for column, values in enumerate((position, velocity, effort)):
            if values is not None:
                states[:, column] = values

    def update_at(self, t: float) -> None:
        """Set the clock to ``t`` and run one manager cycle; no controller may fall back."""
        self.t = t
        events: list[FallbackEvent] = self.manager.update(t, PERIOD)
        assert not events, events

    def step(self, n: int = 1) -> None:
        """Advance the clock by ``n`` periods, one cycle each."""
        for _ in range(n):
            self.update_at(self.t + PERIOD)

    @property
    def commands(self) -> NDArray[np.float64]:
        """The command table handed to hardware (joints × position..damping)."""
        return self.manager.table.commands

    def controller(self, name: str) -> ControllerInterface:
        """A loaded controller by name."""
        return self.manager.controller(name)


@pytest.fixture
def rig() -> Rig:
    """A fresh four-joint rig at t = 0."""
    return Rig()
