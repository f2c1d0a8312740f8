"""The controller plugins: the seed's five mode controllers and the joint-state broadcaster."""

from bar.control import ControllerInterface, ControllerRegistry
from bar.controllers.damping import DampingController, DampingParams
from bar.controllers.joint_state_broadcaster import (
    JointStateBroadcaster,
    JointStateBroadcasterParams,
)
from bar.controllers.mode_controller import ModeController
from bar.controllers.params import ControllerParams
from bar.controllers.remote_policy import RemotePolicyController, RemotePolicyParams
from bar.controllers.rl_policy import RLPolicyController, RLPolicyParams
from bar.controllers.standby import StandbyController, StandbyParams
from bar.controllers.zero_torque import ZeroTorqueController, ZeroTorqueParams

BUILTIN_CONTROLLERS: dict[str, type[ControllerInterface]] = {
    "bar/ZeroTorqueController": ZeroTorqueController,
    "bar/DampingController": DampingController,
    "bar/StandbyController": StandbyController,
    "bar/RLPolicyController": RLPolicyController,
    "bar/RemotePolicyController": RemotePolicyController,
    "bar/JointStateBroadcaster": JointStateBroadcaster,
}


def register_builtin_controllers(registry: ControllerRegistry) -> None:
    """Add bar's own controller types to ``registry``."""
    for name, cls in BUILTIN_CONTROLLERS.items():
        registry.register(name, cls)


def default_registry() -> ControllerRegistry:
    """A registry with bar's controllers and those of installed ``bar.controllers`` plugins."""
    registry = ControllerRegistry()
    register_builtin_controllers(registry)
    return registry


__all__ = [
    "BUILTIN_CONTROLLERS",
    "ControllerParams",
    "DampingController",
    "DampingParams",
    "JointStateBroadcaster",
    "JointStateBroadcasterParams",
    "ModeController",
    "RLPolicyController",
    "RLPolicyParams",
    "RemotePolicyController",
    "RemotePolicyParams",
    "StandbyController",
    "StandbyParams",
    "ZeroTorqueController",
    "ZeroTorqueParams",
    "default_registry",
    "register_builtin_controllers",
]
