"""The MIT-mode motor law, shared by every simulated backend.

tau = clip(kp (q* - q) + kd (dq* - dq) + tau_ff, -tau_max, tau_max)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from bar.control.interfaces import DAMPING, EFFORT, POSITION, STIFFNESS, VELOCITY


def mit_torque(
    commands: NDArray[np.float64],
    q: NDArray[np.float64],
    dq: NDArray[np.float64],
    effort_limit: NDArray[np.float64],
    out: NDArray[np.float64],
    scratch: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Write the clipped MIT torque of each joint into ``out`` (no allocation)."""
    np.subtract(commands[:, POSITION], q, out=out)
    out *= commands[:, STIFFNESS]
    np.subtract(commands[:, VELOCITY], dq, out=scratch)
    scratch *= commands[:, DAMPING]
    out += scratch
    out += commands[:, EFFORT]
    np.clip(out, -effort_limit, effort_limit, out=out)
    return out
