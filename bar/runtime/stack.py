"""Assemble a running stack from a checked robot file.

Order follows the seed's launch: hardware, then the controller manager with every
controller loaded and configured, then the startup controllers (the broadcaster and
``zero_torque_controller``) activated — before, and independently of, any mode manager.
"""

from __future__ import annotations

from dataclasses import dataclass

from bar.config import LoadedConfig
from bar.config.velocity import velocity_ranges
from bar.control import (
    ControllerKind,
    ControllerManager,
    ControllerRegistry,
    ReturnType,
    Strictness,
)
from bar.controllers import default_registry
from bar.errors import BarError
from bar.hardware import Hardware, SimulatedHardware
from bar.hardware.base import WatchesFloatingBase
from bar.modes.checks import soft_states
from bar.modes.machine import soft_candidates
from bar.modes.mode_manager import ModeManager
from bar.modes.spec import Chart, load_chart
from bar.runtime.clock import Clock, SimClock, WallClock
from bar.safety import SafetyMonitor
from bar.transport import Bus
from bar.validation import chart_path, controller_kinds


class StackError(BarError):
    """The stack could not be brought up (a controller failed to configure or activate)."""


@dataclass
class Stack:
    """Everything one robot runs: bus, clock, hardware, controllers, safety, modes."""

    loaded: LoadedConfig
    bus: Bus
    clock: Clock
    hardware: Hardware
    manager: ControllerManager
    safety: SafetyMonitor
    chart: Chart
    mode_manager: ModeManager
    soft_controllers: tuple[str, ...]
    """Where ``manager.go_soft`` goes if the mode manager dies (:func:`soft_candidates`)."""

    @property
    def update_rate(self) -> float:
        """Control loop rate, Hz."""
        return self.manager.update_rate


def make_hardware(loaded: LoadedConfig) -> Hardware:
    """The backend the ``hardware:`` section names."""
    return loaded.config.hardware.create(loaded.robot.joint_limits(), loaded.path.parent)


def build_stack(
    loaded: LoadedConfig,
    hardware: Hardware | None = None,
    clock: Clock | None = None,
    registry: ControllerRegistry | None = None,
    chart: Chart | None = None,
) -> Stack:
    """Create everything and configure every controller (the loop activates the startup set).

    ``loaded`` should have passed :func:`bar.validation.validate_path`; the chart is read
    from the robot file's ``mode_manager.statechart`` unless given.
    """
    hardware = hardware or make_hardware(loaded)
    if clock is None:
        clock = SimClock() if isinstance(hardware, SimulatedHardware) else WallClock()
    bus = Bus()
    cm_spec = loaded.config.controller_manager
    manager = ControllerManager(
        loaded.robot.joint_limits(), cm_spec.update_rate, bus, clock.now,
        registry or default_registry(), base_dir=loaded.path.parent,
    )
    for name, spec in cm_spec.controllers.items():
        manager.load_controller(
            name, spec.type, loaded.params[name], spec.fallback_controllers, spec.update_rate
        )
    for name in cm_spec.controllers:
        if manager.configure_controller(name) is not ReturnType.OK:
            raise StackError(f"controller {name} failed to configure; see the log above")
    if chart is None:
        chart = load_chart(chart_path(loaded))
    kinds = controller_kinds({n: s.type for n, s in cm_spec.controllers.items()},
                             registry or default_registry())
    soft = soft_states(chart, kinds)
    mode_manager = ModeManager(
        loaded.config.mode_manager, chart, manager, bus, clock.now, soft_states=sorted(soft),
        velocity_ranges=velocity_ranges(loaded),
    )
    safety = SafetyMonitor(loaded.config.safety, loaded.robot.joint_limits(), bus)
    if isinstance(hardware, WatchesFloatingBase) and hardware.base is not None:
        safety.watch_base(hardware.base)
    # validate guarantees both candidates are soft; the kind is checked again so that going
    # soft never lands on a stiff controller whatever the chart says.
    soft_controllers = tuple(
        c for c in soft_candidates(chart) if kinds.get(c, ControllerKind.STIFF).is_soft
    )
    return Stack(loaded, bus, clock, hardware, manager, safety, chart, mode_manager,
                 soft_controllers)


def activate_startup_controllers(stack: Stack) -> None:
    """Activate the startup set (after the first hardware read, so positions are real)."""
    result = stack.manager.switch_controller(
        activate=stack.loaded.startup_controllers, strictness=Strictness.STRICT
    )
    if not result.ok:
        raise StackError(f"startup controllers could not be activated: {result.message}")
