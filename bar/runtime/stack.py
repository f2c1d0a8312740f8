"""Assemble a running stack from a checked robot file.

Order follows the seed's launch: hardware, then the controller manager with every
controller loaded and configured, then the startup controllers (the broadcaster and
``zero_torque_controller``) activated — before, and independently of, any mode manager.
"""

from __future__ import annotations

from dataclasses import dataclass

from bar.config import LoadedConfig
from bar.control import ControllerManager, ControllerRegistry, ReturnType, Strictness
from bar.controllers import default_registry
from bar.errors import BarError
from bar.hardware import Hardware, MockHardware, MockHardwareSpec
from bar.runtime.clock import Clock, SimClock, WallClock
from bar.transport import Bus


class StackError(BarError):
    """The stack could not be brought up (a controller failed to configure or activate)."""


@dataclass
class Stack:
    """Everything one robot runs: bus, clock, hardware, controller manager."""

    loaded: LoadedConfig
    bus: Bus
    clock: Clock
    hardware: Hardware
    manager: ControllerManager

    @property
    def update_rate(self) -> float:
        """Control loop rate, Hz."""
        return self.manager.update_rate


def make_hardware(loaded: LoadedConfig) -> Hardware:
    """The backend the ``hardware:`` section names."""
    spec = loaded.config.hardware
    robot = loaded.robot
    if isinstance(spec, MockHardwareSpec):
        return MockHardware(spec, robot.joint_names, [j.effort_limit for j in robot.joints])
    raise StackError(f"hardware type {spec.type!r} is not supported by this build")


def build_stack(
    loaded: LoadedConfig,
    hardware: Hardware | None = None,
    clock: Clock | None = None,
    registry: ControllerRegistry | None = None,
) -> Stack:
    """Create, load, configure, and activate the startup controllers."""
    hardware = hardware or make_hardware(loaded)
    if clock is None:
        clock = SimClock() if hasattr(hardware, "step") else WallClock()
    bus = Bus()
    cm_spec = loaded.config.controller_manager
    manager = ControllerManager(
        loaded.robot.joint_limits(), cm_spec.update_rate, bus, clock.now,
        registry or default_registry(),
    )
    for name, spec in cm_spec.controllers.items():
        manager.load_controller(name, spec.type, loaded.params[name], spec.fallback_controllers)
    for name in cm_spec.controllers:
        if manager.configure_controller(name) is not ReturnType.OK:
            raise StackError(f"controller {name} failed to configure; see the log above")
    return Stack(loaded, bus, clock, hardware, manager)


def activate_startup_controllers(stack: Stack) -> None:
    """Activate the startup set (after the first hardware read, so positions are real)."""
    result = stack.manager.switch_controller(
        activate=stack.loaded.startup_controllers, strictness=Strictness.STRICT
    )
    if not result.ok:
        raise StackError(f"startup controllers could not be activated: {result.message}")
