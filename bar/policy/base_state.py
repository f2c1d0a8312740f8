"""The base state a policy term may read besides the IMU: the base's linear velocity.

:class:`~bar.policy.terms.Frame` carries ``base_linear_velocity`` (m/s, base frame). Where it
comes from:

* **in simulation** — :func:`bar.hardware.mujoco_base_state.sim_base_state_hook`
  publishes :class:`BaseState` on :data:`bar.topics.SIM_BASE_STATE` every tick from
  MuJoCo's floating base (the free joint's linear velocity rotated into the base body's
  frame: IsaacLab's and mjlab's ``root_lin_vel_b``);
* **on a robot** — a state estimator publishes :class:`BaseState` on a topic the
  controller's ``params.base_state_topic`` names. When none is configured and nothing is
  published, a policy that observes ``base_linear_velocity`` is refused at activation,
  saying so: bar does not invent a velocity.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from bar.msgs import Header
from bar.topics import SIM_BASE_STATE


@dataclass(slots=True)
class BaseState:
    """The base's linear velocity (m/s) in the base frame, and its world position (m)."""

    header: Header = field(default_factory=Header)
    linear_velocity: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    position: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))


def base_state_source(topic: str | None) -> str:
    """The topic a policy reads its base state from: ``topic``, else the simulator's."""
    return topic or SIM_BASE_STATE.name


def missing_base_state(topic: str | None) -> str:
    """Why a policy that observes ``base_linear_velocity`` cannot start."""
    if topic:
        return (f"the policy observes base_linear_velocity and nothing was published on "
                f"{topic} (params.base_state_topic): start the state estimator first")
    return ("the policy observes base_linear_velocity, which needs the base's linear "
            f"velocity: a floating-base MuJoCo simulation publishes it on "
            f"{SIM_BASE_STATE.name}; on a robot set params.base_state_topic to your state "
            "estimator's topic (bar.policy.base_state.BaseState messages)")
