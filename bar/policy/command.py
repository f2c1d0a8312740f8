"""The base velocity command as policies read it: topics, components, ranges, Twist helpers.

The command is [vx (m/s), vy (m/s), yaw rate (rad/s)] in the base frame. Requests come in
on :data:`CMD_VEL_TOPIC`; the stack's mode manager (:mod:`bar.modes.velocity`) clamps and
gates them and publishes the command on :data:`VELOCITY_COMMAND_TOPIC`, which the
``velocity_command`` term's controllers and runners read.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from bar.msgs import Header, Twist
from bar.topics import CMD_VEL, VELOCITY_COMMAND

CMD_VEL_TOPIC = CMD_VEL.name
"""Where velocity requests come in (any source)."""
VELOCITY_COMMAND_TOPIC = VELOCITY_COMMAND.name
"""Where the clamped, gated command goes out (the policies read it)."""
COMPONENTS = ("lin_vel_x", "lin_vel_y", "ang_vel_z")
"""The command's components, in order: [vx (m/s), vy (m/s), yaw rate (rad/s)]."""
DEFAULT_RANGES: dict[str, tuple[float, float]] = {
    "lin_vel_x": (-0.5, 0.5), "lin_vel_y": (-0.3, 0.3), "ang_vel_z": (-0.5, 0.5)}
"""Used for a component neither ``joy.velocity_ranges`` nor the policy gives: slow."""


def resolve_ranges(joy: Mapping[Any, Sequence[float]] | None,
                   policy: Mapping[Any, Sequence[float]] | None) -> np.ndarray:
    """(3, 2) [low, high] per component: the joy params', else the policy's, else slow."""
    out = np.zeros((3, 2))
    for i, key in enumerate(COMPONENTS):
        chosen = (joy or {}).get(key) or (policy or {}).get(key) or DEFAULT_RANGES[key]
        out[i] = [float(chosen[0]), float(chosen[1])]
    return out


def request_values(msg: object) -> tuple[float, float, float] | None:
    """[vx, vy, yaw_rate] of a Twist request; None if it is not a Twist of finite numbers."""
    if not isinstance(msg, Twist):
        return None
    try:
        values = (float(msg.linear[0]), float(msg.linear[1]), float(msg.angular[2]))
    except (IndexError, TypeError, ValueError):
        return None
    return values if all(math.isfinite(v) for v in values) else None


def twist(vx: float, vy: float, yaw_rate: float, stamp: float = 0.0) -> Twist:
    """The Twist that requests [vx, vy, yaw_rate]."""
    return Twist(Header(stamp), np.array([vx, vy, 0.0]), np.array([0.0, 0.0, yaw_rate]))


def command_of(msg: object, out: np.ndarray) -> bool:
    """[vx, vy, yaw_rate] of a ``/velocity_command`` Twist into ``out``; False (and ``out``
    untouched) when it is not a Twist of finite numbers."""
    values = request_values(msg)
    if values is None:
        return False
    out[0], out[1], out[2] = values
    return True
