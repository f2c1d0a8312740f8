"""The ros2_control-shaped core: interfaces, the controller interface, registry, manager."""

from bar.control.controller import (
    ControllerContext,
    ControllerInterface,
    ControllerKind,
    LifecycleState,
    ReturnType,
)
from bar.control.interfaces import (
    COMMAND_INTERFACES,
    DAMPING,
    EFFORT,
    POSITION,
    STATE_INTERFACES,
    STIFFNESS,
    VELOCITY,
    InterfaceTable,
    all_command_interfaces,
    all_state_interfaces,
    interface_name,
)
from bar.control.limits import CommandLimiter, JointLimits
from bar.control.manager import ControllerManager, MeasuredState
from bar.control.registry import ENTRY_POINT_GROUP, ControllerRegistry, UnknownControllerType
from bar.control.results import (
    ControllerInfo,
    ControllerLoadError,
    FallbackEvent,
    Strictness,
    SwitchResult,
)
from bar.control.switching import SwitchPlan

__all__ = [
    "COMMAND_INTERFACES",
    "DAMPING",
    "EFFORT",
    "ENTRY_POINT_GROUP",
    "POSITION",
    "STATE_INTERFACES",
    "STIFFNESS",
    "VELOCITY",
    "CommandLimiter",
    "ControllerContext",
    "ControllerInfo",
    "ControllerInterface",
    "ControllerKind",
    "ControllerLoadError",
    "ControllerManager",
    "ControllerRegistry",
    "FallbackEvent",
    "InterfaceTable",
    "JointLimits",
    "LifecycleState",
    "MeasuredState",
    "ReturnType",
    "Strictness",
    "SwitchPlan",
    "SwitchResult",
    "UnknownControllerType",
    "all_command_interfaces",
    "all_state_interfaces",
    "interface_name",
]
