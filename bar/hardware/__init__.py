"""Hardware backends behind one protocol: ``mock`` here; MuJoCo and MIT-mode CAN to come."""

from bar.hardware.base import Hardware, HardwareState, SimulatedHardware
from bar.hardware.mit_law import mit_torque
from bar.hardware.mock import MockHardware, MockHardwareSpec

__all__ = [
    "Hardware",
    "HardwareState",
    "MockHardware",
    "MockHardwareSpec",
    "SimulatedHardware",
    "mit_torque",
]
