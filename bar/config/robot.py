"""The robot file's schema: robot, hardware, controller manager, mode manager, safety.

Only the shape of the file is checked here; checks that relate sections to each other
(a controller's joints exist in the robot, poses lie inside limits, fallbacks exist) are in
:mod:`bar.config.checks`, and each controller's ``params`` are validated against that
controller's own model there too.
"""

from __future__ import annotations

from typing import Any

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationInfo,
    field_validator,
    model_validator,
)

from bar.config.mode_manager import ModeManagerParams
from bar.config.ros2_spec import Ros2Spec
from bar.control import JointLimits
from bar.controllers.params import DEFER_CHECKS
from bar.hardware import HardwareSpec, MockHardwareSpec
from bar.policy.runner_spec import PolicyRunnerSpec
from bar.safety.spec import SafetySpec
from bar.transport.spec import TransportSpec


class Spec(BaseModel):
    """Base of every section: unknown keys are errors, NaN and infinity are refused."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class JointSpec(Spec):
    """One joint, in command order, with its limits."""

    name: str = Field(min_length=1)
    position_limits: tuple[float, float] = Field(description="[lower, upper], rad.")
    velocity_limit: float = Field(gt=0, description="rad/s.")
    effort_limit: float = Field(gt=0, description="N m.")
    stiffness_limit: float | None = Field(
        default=None, gt=0, description="Largest K_p accepted, N m/rad (default: robot's)."
    )
    damping_limit: float | None = Field(
        default=None, gt=0, description="Largest K_d accepted, N m s/rad (default: robot's)."
    )

    @field_validator("position_limits")
    @classmethod
    def _ordered(cls, limits: tuple[float, float]) -> tuple[float, float]:
        lower, upper = limits
        if not lower < upper:
            raise ValueError(
                f"lower limit {lower} must be below upper limit {upper} (write [lower, upper])"
            )
        return limits


class RobotSpec(Spec):
    """The robot: its joints in command order, and default gain limits."""

    name: str = Field(min_length=1)
    joints: list[JointSpec] = Field(min_length=1)
    stiffness_limit: float = Field(default=500.0, gt=0, description="Default K_p limit.")
    damping_limit: float = Field(default=50.0, gt=0, description="Default K_d limit.")

    @model_validator(mode="after")
    def _unique_names(self, info: ValidationInfo) -> RobotSpec:
        if (info.context or {}).get(DEFER_CHECKS):
            return self  # the config loader reports duplicates at the line of each one
        seen: set[str] = set()
        for joint in self.joints:
            if joint.name in seen:
                raise ValueError(f"joint {joint.name!r} is listed twice")
            seen.add(joint.name)
        return self

    @property
    def joint_names(self) -> list[str]:
        """Joint names in command order."""
        return [j.name for j in self.joints]

    def joint_limits(self) -> list[JointLimits]:
        """The limits the command limiter enforces."""
        return [
            JointLimits(
                name=j.name,
                position_min=j.position_limits[0],
                position_max=j.position_limits[1],
                velocity_max=j.velocity_limit,
                effort_max=j.effort_limit,
                stiffness_max=j.stiffness_limit or self.stiffness_limit,
                damping_max=j.damping_limit or self.damping_limit,
            )
            for j in self.joints
        ]



class ControllerSpec(Spec):
    """One controller: its type, its parameters, and where it falls back to."""

    type: str = Field(description="Registered type name, e.g. bar/StandbyController.")
    params: dict[str, Any] = Field(default_factory=dict)
    fallback_controllers: list[str] = Field(default_factory=list)
    update_rate: float = Field(
        default=0.0,
        ge=0,
        description=(
            "How often its update() runs, Hz: a divisor of controller_manager.update_rate "
            "(it runs every k-th cycle). 0: the manager's rate."
        ),
    )


class ControllerManagerSpec(Spec):
    """The controller manager: rate, controllers, and which start active."""

    update_rate: float = Field(default=500.0, gt=0, description="Control loop rate, Hz.")
    controllers: dict[str, ControllerSpec] = Field(default_factory=dict)
    ros2_parameters: str | None = Field(
        default=None,
        description="A ROS 2 parameter file (relative to this file) holding the controllers.",
    )
    startup_controllers: list[str] | None = Field(
        default=None,
        description=(
            "Activated at start, before the mode manager. Default: every broadcaster and "
            "zero_torque_controller."
        ),
    )


class RobotConfig(Spec):
    """A whole robot file."""

    robot: RobotSpec
    hardware: HardwareSpec = Field(default_factory=MockHardwareSpec)
    controller_manager: ControllerManagerSpec
    mode_manager: ModeManagerParams = Field(default_factory=ModeManagerParams)
    safety: SafetySpec = Field(default_factory=SafetySpec)
    transport: TransportSpec = Field(default_factory=TransportSpec)
    policy_runner: PolicyRunnerSpec | None = None
    ros2: Ros2Spec = Field(default_factory=Ros2Spec)
