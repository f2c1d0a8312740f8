"""The ``hardware:`` section for ``type: mujoco``: what a robot file says about its simulation.

Kept apart from :mod:`bar.hardware.mujoco` so that reading and checking a robot file
(``bar validate``, ``bar diagram``) does not import MuJoCo; the simulation is imported when
one is built or its model is compiled for a check.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from pydantic import Field

from bar.control.limits import JointLimits
from bar.errors import HardwareError
from bar.spec import StrictSpec

if TYPE_CHECKING:
    from bar.hardware.mujoco import MujocoHardware

FELL_FRACTION = 0.5
"""Default ``hardware.fall_height_fraction``: a base lower than this fraction of its
standing height (above the robot's lowest point at start) has fallen."""


class SupportSpec(StrictSpec):
    """``hardware.support``: a simulated gantry for a floating base (see docs/sim.md)."""

    type: Literal["weld"] = Field(
        default="weld", description="weld: the base held at its starting pose until released."
    )
    release_on_states: list[str] = Field(
        default_factory=list,
        description="Release when the statechart enters one of these states (bar sim).",
    )


class MujocoHardwareSpec(StrictSpec):
    """The ``hardware:`` section for ``type: mujoco``."""

    type: Literal["mujoco"] = "mujoco"
    model: str = Field(description="MJCF file, relative to the robot file.")
    base: Literal["fixed", "floating"] = Field(
        default="fixed", description="fixed: on its stand; floating: a free joint on the base."
    )
    base_body: str | None = Field(
        default=None, description="The base body; default: the first body with joints."
    )
    timestep: float | None = Field(
        default=None, ge=1e-5, le=0.1,
        description="Physics step, s, [1e-5, 0.1]; default: the model's.",
    )
    keyframe: str | None = Field(default=None, description="Initial state from this keyframe.")
    support: SupportSpec | None = Field(
        default=None,
        description="Hold a floating base until released; null = none; ignored on a fixed base.",
    )
    fall_height_fraction: float = Field(
        default=FELL_FRACTION, gt=0, lt=1,
        description="A floating base lower than this fraction of its standing height fell.",
    )
    integrator: Literal["Euler", "implicit", "implicitfast", "RK4"] | None = Field(
        default=None,
        description="MuJoCo's integrator; default: the model's (bar init writes implicitfast "
                    "for a model on Euler, which integrates the MIT damping explicitly).",
    )
    imu_orientation_sensor: str | None = Field(
        default=None, description="framequat sensor; default: found in the model (below)."
    )
    imu_gyro_sensor: str | None = Field(
        default=None, description="gyro sensor; default: found in the model."
    )
    imu_accelerometer_sensor: str | None = Field(
        default=None, description="accelerometer sensor; default: found in the model."
    )

    def model_path(self, base_dir: Path) -> Path:
        """The MJCF file."""
        return (base_dir / self.model).resolve()

    @property
    def holds_base(self) -> bool:
        """Whether a support holds the base: only a floating base has anything to hold."""
        # A support on a fixed base has nothing to hold: the robot file can switch base with
        # one word (bar_lite.yaml carries one for its floating variant).
        return self.support is not None and self.base == "floating"

    def create(self, joints: Sequence[JointLimits], base_dir: Path) -> MujocoHardware:
        """Compile the model for ``joints``; raises :class:`ModelError` plainly."""
        from bar.hardware.mujoco import MujocoHardware

        return MujocoHardware(self, joints, base_dir)

    def problems(
        self, joints: Sequence[JointLimits], base_dir: Path, update_rate: float
    ) -> list[tuple[str, str]]:
        """What ``bar validate`` reports: the model compiles, joints match, steps fit a tick."""
        from bar.hardware.mujoco_model import ModelError

        try:
            hw = self.create(joints, base_dir)
        except ModelError as exc:
            return [("model", str(exc))]
        try:
            hw.substeps(1.0 / update_rate)
        except HardwareError as exc:
            return [("timestep", str(exc))]
        return []
