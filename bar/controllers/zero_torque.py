"""``bar/ZeroTorqueController``: the startup default and the softest fallback.

Claims all five command interfaces of every joint and writes 0 to each, every tick: no
stiffness, no damping, no feed-forward torque. The motors are limp.
"""

from __future__ import annotations

from bar.control import ControllerKind, ReturnType
from bar.controllers.mode_controller import ModeController
from bar.controllers.params import ControllerParams


class ZeroTorqueParams(ControllerParams):
    """Parameters of ``bar/ZeroTorqueController``: only ``joints``."""


class ZeroTorqueController(ModeController):
    """Writes zero to position, velocity, effort, stiffness and damping of every joint."""

    Params = ZeroTorqueParams
    kind = ControllerKind.SOFT
    params: ZeroTorqueParams

    def update(self, time: float, period: float) -> ReturnType:
        self.command.fill(0.0)
        return ReturnType.OK
