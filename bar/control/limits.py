"""The last gate before hardware: every command finite and inside the robot's limits.

Runs after every controller-manager cycle on the whole command table. The fast path is a
sum and an in-place clip on preallocated bounds; only a non-finite value takes the slow
path, which replaces that joint's row with a zero-torque command and counts the event.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bar.control.interfaces import DAMPING, EFFORT, POSITION, STIFFNESS, VELOCITY
from bar.fast_numpy import dot


@dataclass(frozen=True, slots=True)
class JointLimits:
    """One joint's limits: position (rad), velocity (rad/s), effort (N m) and gain ranges."""

    name: str
    position_min: float
    position_max: float
    velocity_max: float
    effort_max: float
    stiffness_max: float
    """Largest K_p accepted (N m/rad)."""
    damping_max: float
    """Largest K_d accepted (N m s/rad)."""


class CommandLimiter:
    """Clamps a commands table (joints × 5) in place to per-joint bounds."""

    def __init__(self, limits: Sequence[JointLimits]) -> None:
        n = len(limits)
        self.joint_names = tuple(lim.name for lim in limits)
        self.lower: NDArray[np.float64] = np.zeros((n, 5))
        self.upper: NDArray[np.float64] = np.zeros((n, 5))
        for i, lim in enumerate(limits):
            self.lower[i, POSITION], self.upper[i, POSITION] = lim.position_min, lim.position_max
            self.lower[i, VELOCITY], self.upper[i, VELOCITY] = -lim.velocity_max, lim.velocity_max
            self.lower[i, EFFORT], self.upper[i, EFFORT] = -lim.effort_max, lim.effort_max
            self.upper[i, STIFFNESS] = lim.stiffness_max
            self.upper[i, DAMPING] = lim.damping_max
        self.nonfinite_events = 0
        """Cycles in which at least one command was not finite."""
        self.last_nonfinite_joints: tuple[str, ...] = ()
        self._bound: NDArray[np.float64] | None = None
        self._flat: NDArray[np.float64] | None = None

    def apply(self, commands: NDArray[np.float64]) -> bool:
        """Clamp in place; return False if some row was non-finite (and was zeroed)."""
        if commands is not self._bound:
            self._bound = commands
            self._flat = commands.reshape(-1) if commands.flags.c_contiguous else None
        flat = self._flat
        # The dot product of the table with itself is NaN or inf when any value is (one BLAS
        # call, cheaper than a sum's reduction); huge finite values overflow it too, and the
        # slow path below tells those apart.
        total = float(dot(flat, flat)) if flat is not None else float(np.sum(commands))
        finite = math.isfinite(total)
        if not finite:
            bad = ~np.isfinite(commands).all(axis=1)
            if bad.any():
                commands[bad] = 0.0
                self.nonfinite_events += 1
                self.last_nonfinite_joints = tuple(
                    self.joint_names[i] for i in np.flatnonzero(bad)
                )
            else:  # only an overflowing sum of huge finite values; the clip handles them
                finite = True
        # maximum/minimum rather than np.clip: same result, a third of the call overhead.
        np.maximum(commands, self.lower, out=commands)
        np.minimum(commands, self.upper, out=commands)
        return finite
