"""MIT-mode CAN motors (CubeMars AK, Damiao DM, Mini Cheetah firmware) through python-can.

* :mod:`~bar.hardware.mit.codec` — command and reply frames, special frames, vectorized;
* :mod:`~bar.hardware.mit.motors` — the motor models' ranges, with their sources;
* :mod:`~bar.hardware.mit.mapping` — joint ↔ motor conversion and the motor table's entries;
* :mod:`~bar.hardware.mit.spec` — the ``hardware: {type: mit_can}`` section and its checks;
* :mod:`~bar.hardware.mit.driver` — the driver (start, read, write, stop);
* :mod:`~bar.hardware.mit.faults` — which motors are faulted and why;
* :mod:`~bar.hardware.mit.sim_motors` — simulated firmware (threads on python-can's
  ``virtual`` bus, for unit tests);
* :mod:`~bar.hardware.mit.sim_codec` — the simulated firmware's codec as tables (the same
  frames, one at a time);
* :mod:`~bar.hardware.mit.sim_process` — the simulated firmware in its own processes;
* :mod:`~bar.hardware.mit.socket_bus` — the socket-pair CAN bus between the two;
* :mod:`~bar.hardware.mit.canbus` — opening buses with plain errors, scanning for ids.
"""


from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from bar.hardware.mit.motors import PRESETS, MotorModel
from bar.hardware.mit.simulation_spec import SimulationSpec
from bar.hardware.mit.spec import MitCanHardwareSpec

if TYPE_CHECKING:
    from bar.hardware.mit.driver import Counters, MitCanHardware
    from bar.hardware.mit.sim_motors import SimulatedMotor, SimulatedMotors

# The driver and the simulated firmware (python-can, threads, processes) load on first use,
# so checking a robot file imports only the spec.
_LAZY = {"Counters": "bar.hardware.mit.driver", "MitCanHardware": "bar.hardware.mit.driver",
         "SimulatedMotor": "bar.hardware.mit.sim_motors",
         "SimulatedMotors": "bar.hardware.mit.sim_motors"}


def __getattr__(name: str) -> Any:
    """The driver's and the simulated firmware's names, imported when first asked (PEP 562)."""
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'bar.hardware.mit' has no attribute {name!r}")


__all__ = [
    "PRESETS",
    "Counters",
    "MitCanHardware",
    "MitCanHardwareSpec",
    "MotorModel",
    "SimulatedMotor",
    "SimulatedMotors",
    "SimulationSpec",
]
