"""Hardware backends behind one protocol: ``mock``, ``mujoco``, ``mit_can``."""

from typing import Annotated

from pydantic import Field

from bar.hardware.base import Hardware, HardwareState, SimulatedHardware
from bar.hardware.mit import MitCanHardware, MitCanHardwareSpec
from bar.hardware.mit_law import mit_torque
from bar.hardware.mock import MockHardware, MockHardwareSpec
from bar.hardware.mujoco import MujocoHardware, MujocoHardwareSpec

# One entry per backend; each spec's ``create(joints, base_dir)`` builds its backend.
HardwareSpec = Annotated[
    MockHardwareSpec | MujocoHardwareSpec | MitCanHardwareSpec, Field(discriminator="type")
]

__all__ = [
    "Hardware",
    "HardwareSpec",
    "HardwareState",
    "MitCanHardware",
    "MitCanHardwareSpec",
    "MockHardware",
    "MockHardwareSpec",
    "MujocoHardware",
    "MujocoHardwareSpec",
    "SimulatedHardware",
    "mit_torque",
]
