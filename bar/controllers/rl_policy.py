"""``bar/RLPolicyController``: a policy evaluated inside the control loop.

Every tick: action = policy(observation); position = q_default + action_scale · action,
velocity 0, effort 0, stiffness and damping the per-joint gains. With ``observation_dim``
and ``action_dim`` both 0 the policy is the seed's ConstantHoldPolicy (zero action), so the
robot holds ``default_joint_position``. The IMU is read from ``imu_topic`` for the
observation terms of real policies.
"""

from __future__ import annotations

import numpy as np
from pydantic import Field

from bar.control import (
    DAMPING,
    POSITION,
    STIFFNESS,
    ControllerInterface,
    ReturnType,
    all_command_interfaces,
)
from bar.controllers.params import ControllerParams
from bar.msgs import Imu
from bar.policy import ConstantHoldPolicy, Policy
from bar.transport import RealtimeBuffer, reliable


class RLPolicyParams(ControllerParams):
    """Parameters of ``bar/RLPolicyController``."""

    per_joint = ("default_joint_position", "action_scale", "stiffness", "damping")
    pose_fields = ("default_joint_position",)
    stiffness_fields = ("stiffness",)
    damping_fields = ("damping",)

    default_joint_position: list[float] = Field(
        description="q_default (rad): observation offset and pos_cmd = q_default + scale * a."
    )
    action_scale: list[float] = Field(description="Per-joint action scale (rad per unit).")
    stiffness: list[float] = Field(description="Per-joint K_p (N m/rad) written every tick.")
    damping: list[float] = Field(description="Per-joint K_d (N m s/rad) written every tick.")
    observation_dim: int = Field(default=0, ge=0, description="0 → ConstantHoldPolicy.")
    action_dim: int = Field(default=0, ge=0, description="0 → ConstantHoldPolicy.")
    imu_topic: str = Field(default="/imu/data", description="Where the IMU is read from.")

    def issues(self) -> list[tuple[str, str]]:
        out = super().issues()
        n = len(self.joints)
        if self.action_dim not in (0, n):
            out.append(("action_dim", f"action_dim is {self.action_dim}; joints has {n}"))
        if (self.observation_dim == 0) != (self.action_dim == 0):
            out.append(
                ("observation_dim",
                 "observation_dim and action_dim must both be 0 (ConstantHoldPolicy) or both > 0")
            )
        for key in ("stiffness", "damping"):
            if any(v < 0 for v in getattr(self, key)):
                out.append((key, f"{key} values must be >= 0"))
        return out


class RLPolicyController(ControllerInterface):
    """Runs a :class:`~bar.policy.Policy` every tick and maps its action to MIT commands."""

    Params = RLPolicyParams
    params: RLPolicyParams

    def command_interface_configuration(self) -> list[str]:
        return all_command_interfaces(self.params.joints)

    def make_policy(self) -> Policy:
        """The policy to run; subclasses and later tiers override this seam."""
        p = self.params
        if p.observation_dim == 0 and p.action_dim == 0:
            return ConstantHoldPolicy(len(p.joints))
        raise NotImplementedError(
            f"{self.name}: observation_dim/action_dim > 0 needs an ONNX policy, "
            "which this version of bar does not load yet"
        )

    def on_configure(self) -> ReturnType:
        p = self.params
        try:
            self.policy = self.make_policy()
        except NotImplementedError as exc:
            self.log.error("%s", exc)
            return ReturnType.ERROR
        self.default_position = np.asarray(p.default_joint_position, dtype=float)
        self.action_scale = np.asarray(p.action_scale, dtype=float)
        self.observation = np.zeros(self.policy.observation_dim)
        self._row = np.zeros((len(p.joints), 5))
        self._row[:, STIFFNESS] = p.stiffness
        self._row[:, DAMPING] = p.damping
        self._scratch = np.zeros(len(p.joints))
        self.imu: RealtimeBuffer[Imu] = RealtimeBuffer()
        self._imu_sub = self.context.bus.subscribe(p.imu_topic, self.imu.write, reliable(1))
        return ReturnType.OK

    def on_activate(self) -> ReturnType:
        self.policy.reset()
        return ReturnType.OK

    def on_cleanup(self) -> ReturnType:
        self._imu_sub.close()
        return ReturnType.OK

    def update(self, time: float, period: float) -> ReturnType:
        action = self.policy.act(self.observation)
        np.multiply(self.action_scale, action, out=self._scratch)
        self._scratch += self.default_position
        self._row[:, POSITION] = self._scratch
        np.copyto(self.command, self._row)
        return ReturnType.OK
