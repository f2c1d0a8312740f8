"""``mock`` hardware: in-memory joints that follow the MIT law with simple dynamics.

Each joint is an independent rotor: I q'' = tau - b q' - g sin(q), integrated with
semi-implicit Euler over ``substeps`` steps per control tick. Enough to exercise every
controller and the whole stack quickly and deterministically, without a simulator. Faults
can be injected by setting the public attributes (``motor_fault``, ``silent``,
``imu_orientation``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from bar.control.limits import JointLimits
from bar.fast_numpy import copyto
from bar.hardware.base import HardwareState
from bar.hardware.mit_law import mit_torque
from bar.spec import StrictSpec


class MockHardwareSpec(StrictSpec):
    """The ``hardware:`` section for ``type: mock``."""

    type: Literal["mock"] = "mock"
    inertia: float = Field(
        default=0.05, ge=1e-6, le=100,
        description="Rotor inertia of every joint, kg m², [1e-6, 100].",
    )
    friction: float = Field(
        default=0.1, ge=0, le=1000, description="Viscous friction, N m s/rad, [0, 1000]."
    )
    gravity_torque: float = Field(
        default=0.0, ge=0, le=10_000,
        description="Peak gravity torque g in g·sin(q), N m, [0, 10000].",
    )
    substeps: int = Field(
        default=4, ge=1, le=1000, description="Integration steps per control tick, [1, 1000]."
    )
    initial_position: list[Annotated[float, Field(ge=-1000, le=1000)]] | None = Field(
        default=None, description="Joint positions at start (rad, ±1000); default all zeros."
    )

    def create(self, joints: Sequence[JointLimits], base_dir: Path) -> MockHardware:
        """The backend for a robot with ``joints`` (``base_dir``: the robot file's folder)."""
        return MockHardware(self, [j.name for j in joints], [j.effort_max for j in joints])

    def problems(
        self, joints: Sequence[JointLimits], base_dir: Path, update_rate: float
    ) -> list[tuple[str, str]]:
        """What ``bar validate`` reports under ``hardware:``: the initial pose fits the robot."""
        if self.initial_position is not None and len(self.initial_position) != len(joints):
            return [("initial_position", f"{len(self.initial_position)} values for "
                     f"{len(joints)} joints")]
        return []


class MockHardware:
    """Simulated joints in numpy; implements :class:`~bar.hardware.SimulatedHardware`."""

    def __init__(
        self, spec: MockHardwareSpec, joint_names: Sequence[str], effort_limit: Sequence[float]
    ) -> None:
        n = len(joint_names)
        self.spec = spec
        self.joint_names: Sequence[str] = tuple(joint_names)
        self.state = HardwareState.zeros(n)
        self.effort_limit = np.asarray(effort_limit, dtype=float)
        self.q = np.zeros(n) if spec.initial_position is None else np.array(spec.initial_position)
        self.dq = np.zeros(n)
        self.tau = np.zeros(n)
        self.commands = np.zeros((n, 5))
        self._scratch = np.zeros(n)
        self.time = 0.0
        self.silent = False
        """When True, ``read`` stops refreshing the state (a bus that went quiet)."""
        self.motor_fault = self.state.motor_fault
        self.imu_orientation = self.state.imu_orientation
        self.started = False

    def start(self) -> None:
        """Nothing to open."""
        self.started = True

    def read(self, time: float) -> None:
        """Copy the simulated joints into ``state`` (unless ``silent``)."""
        if self.silent:
            return
        s = self.state
        copyto(s.position, self.q)
        copyto(s.velocity, self.dq)
        copyto(s.effort, self.tau)
        s.last_update.fill(time)

    def write(self, commands: NDArray[np.float64], time: float) -> None:
        """Latch the commands for the next ``step``."""
        copyto(self.commands, commands)

    def step(self, period: float) -> None:
        """Integrate ``period`` seconds under the latched commands."""
        spec = self.spec
        h = period / spec.substeps
        for _ in range(spec.substeps):
            mit_torque(self.commands, self.q, self.dq, self.effort_limit, self.tau, self._scratch)
            accel = self._scratch
            np.multiply(self.dq, -spec.friction, out=accel)
            accel += self.tau
            if spec.gravity_torque:
                accel -= spec.gravity_torque * np.sin(self.q)
            accel /= spec.inertia
            accel *= h
            self.dq += accel
            self.q += self.dq * h
        self.time += period

    def stop(self) -> None:
        """Zero the commands."""
        self.commands.fill(0.0)
        self.started = False
