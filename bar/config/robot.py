"""The robot file's schema: robot, hardware, controller manager, mode manager, safety.

Only the shape of the file is checked here. Each section's model belongs to the package
that reads it (``mode_manager:`` to :mod:`bar.modes.params`, ``safety:`` to
:mod:`bar.safety.spec`, ``hardware:`` to :mod:`bar.hardware`, ``transport:`` to
:mod:`bar.transport.spec`, ``policy_runner:`` to :mod:`bar.policy.runner_spec`); this module
composes them. Each controller's ``params`` are validated against its type's model in
:mod:`bar.config.schema`, and checks that relate sections to each other (a controller's
joints exist in the robot, poses lie inside limits, fallbacks exist) are registered in
:mod:`bar.config.checks`.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field, ValidationInfo, field_validator, model_validator

from bar.config.ros2_spec import Ros2Spec
from bar.control import JointLimits
from bar.controllers.params import DEFER_CHECKS
from bar.hardware import HardwareSpec, MockHardwareSpec
from bar.modes.params import ModeManagerParams
from bar.policy.runner_spec import PolicyRunnerSpec
from bar.safety.spec import SafetySpec
from bar.spec import StrictSpec
from bar.transport.spec import TransportSpec, namespace_of

Position = Annotated[float, Field(ge=-1000, le=1000)]
"""A joint position, rad (within ±1000: about 160 turns)."""


class Spec(StrictSpec):
    """Base of every section of the robot file (see :class:`bar.spec.StrictSpec`)."""

class JointSpec(Spec):
    """One joint, in command order, with its limits."""

    name: str = Field(min_length=1)
    position_limits: tuple[Position, Position] = Field(
        description="[lower, upper], rad, each within ±1000."
    )
    velocity_limit: float = Field(gt=0, le=1000, description="rad/s, (0, 1000].")
    effort_limit: float = Field(gt=0, le=10_000, description="N m, (0, 10000].")
    stiffness_limit: float | None = Field(
        default=None, gt=0, le=10_000,
        description="Largest K_p accepted, N m/rad, (0, 10000] (default: robot's).",
    )
    damping_limit: float | None = Field(
        default=None, gt=0, le=1000,
        description="Largest K_d accepted, N m s/rad, (0, 1000] (default: robot's).",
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
    stiffness_limit: float = Field(
        default=500.0, gt=0, le=10_000, description="Default K_p limit, N m/rad, (0, 10000]."
    )
    damping_limit: float = Field(
        default=50.0, gt=0, le=1000, description="Default K_d limit, N m s/rad, (0, 1000]."
    )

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

    update_rate: float = Field(
        default=500.0, ge=1, le=10_000, description="Control loop rate, Hz, [1, 10000]."
    )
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

    @model_validator(mode="after")
    def _transport_namespace(self) -> RobotConfig:
        # Keys carry the robot's name unless the file names another namespace, so two
        # stacks on one machine never cross (docs/transport.md).
        if self.transport.namespace is None:
            self.transport = self.transport.model_copy(
                update={"namespace": namespace_of(self.robot.name)})
        return self
    ros2: Ros2Spec = Field(default_factory=Ros2Spec)
