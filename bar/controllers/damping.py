"""``bar/DampingController``: the compliant fail-safe.

On activation it captures the joint positions. Every tick it writes position = captured,
velocity 0, effort 0, stiffness 0 and damping = ``damping[i]`` (or ``damping_scalar`` for
every joint when ``damping`` is empty). With no stiffness there is no restoring force; the
damping resists motion, so the robot sinks slowly under gravity instead of falling.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from bar.control import DAMPING, POSITION, ControllerKind, ReturnType
from bar.controllers.mode_controller import ModeController
from bar.controllers.params import ControllerParams
from bar.fast_numpy import copyto


class DampingParams(ControllerParams):
    """Parameters of ``bar/DampingController``."""

    per_joint_or_empty = ("damping",)
    damping_fields = ("damping",)

    damping: list[float] = Field(
        default_factory=list,
        description="Per-joint damping K_d (N m s/rad). Empty → use damping_scalar.",
    )
    damping_scalar: float = Field(
        default=1.0, ge=0.0, le=1000,
        description="K_d (N m s/rad, [0, 1000]) for every joint when damping is empty.",
    )

    def issues(self) -> list[tuple[str, str]]:
        out = super().issues()
        out += [("damping", f"damping[{i}] is {d}; must be >= 0")
                for i, d in enumerate(self.damping) if d < 0]
        return out


class DampingController(ModeController):
    """Holds the captured position with zero stiffness and per-joint damping."""

    Params = DampingParams
    kind = ControllerKind.SOFT
    params: DampingParams

    def on_configure(self) -> ReturnType:
        n = len(self.params.joints)
        p = self.params
        self.damping_value = (
            np.asarray(p.damping, dtype=float) if p.damping else np.full(n, p.damping_scalar)
        )
        self.captured_position = np.zeros(n)
        self._row = np.zeros((n, 5))
        return ReturnType.OK

    def on_activate(self) -> ReturnType:
        self.captured_position[:] = self.state[:, POSITION]
        self._row.fill(0.0)
        self._row[:, POSITION] = self.captured_position
        self._row[:, DAMPING] = self.damping_value
        return ReturnType.OK

    def update(self, time: float, period: float) -> ReturnType:
        copyto(self.command, self._row)
        return ReturnType.OK
