"""Hardware backends behind one protocol: ``mock``, ``mujoco``, ``mit_can``.

The specs (what a robot file says) are imported here; the backends themselves
(:class:`MujocoHardware` imports MuJoCo, :class:`MitCanHardware` python-can's buses and the
simulated firmware) load on first use, so reading and checking a robot file stays light.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Annotated, Any

from pydantic import Field

from bar.hardware.base import Hardware, HardwareState, SimulatedHardware
from bar.hardware.mit.spec import MitCanHardwareSpec
from bar.hardware.mit_law import mit_torque
from bar.hardware.mock import MockHardware, MockHardwareSpec
from bar.hardware.mujoco_spec import MujocoHardwareSpec

if TYPE_CHECKING:
    from bar.hardware.mit.driver import MitCanHardware
    from bar.hardware.mujoco import MujocoHardware

# One entry per backend; each spec's ``create(joints, base_dir)`` builds its backend.
HardwareSpec = Annotated[
    MockHardwareSpec | MujocoHardwareSpec | MitCanHardwareSpec, Field(discriminator="type")
]

_BACKENDS = {"MujocoHardware": "bar.hardware.mujoco", "MitCanHardware": "bar.hardware.mit.driver"}


def __getattr__(name: str) -> Any:
    """The backends, imported when first asked for (PEP 562)."""
    if name in _BACKENDS:
        return getattr(import_module(_BACKENDS[name]), name)
    raise AttributeError(f"module 'bar.hardware' has no attribute {name!r}")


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
