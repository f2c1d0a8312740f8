"""The base state a policy term may read besides the IMU: the base's linear velocity.

:class:`~bar.policy.terms.Frame` carries ``base_linear_velocity`` (m/s, base frame). Where it
comes from:

* **in simulation** — :func:`sim_base_state_hook` publishes :class:`BaseState` on
  :data:`bar.topics.SIM_BASE_STATE` every tick from MuJoCo's floating base (the free joint's
  linear velocity rotated into the base body's frame: IsaacLab's and mjlab's
  ``root_lin_vel_b``);
* **on a robot** — a state estimator publishes :class:`BaseState` on a topic the
  controller's ``params.base_state_topic`` names. When none is configured and nothing is
  published, a policy that observes ``base_linear_velocity`` is refused at activation,
  saying so: bar does not invent a velocity.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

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


def sim_base_state_hook(bus: Any, hardware: Any) -> Callable[[float], None] | None:
    """A tick hook publishing MuJoCo's floating base state, or None for other hardware."""
    model = getattr(hardware, "model", None)
    data = getattr(hardware, "data", None)
    body = getattr(hardware, "base_body", None)
    if model is None or data is None or body is None or not getattr(hardware, "floating", False):
        return None
    import mujoco

    body_id = model.body(body).id
    joint = int(model.body_jntadr[body_id])
    if joint < 0 or model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
        return None
    dof = int(model.jnt_dofadr[joint])
    qpos = int(model.jnt_qposadr[joint])
    publisher = bus.publisher(SIM_BASE_STATE.name, SIM_BASE_STATE.qos)

    def publish(t: float) -> None:
        if not publisher.has_subscribers:
            return
        rotation = data.xmat[body_id].reshape(3, 3)
        # qvel of a free joint: world-frame linear velocity of the body origin.
        velocity = rotation.T @ data.qvel[dof:dof + 3]
        publisher.publish(BaseState(Header(t), velocity, data.qpos[qpos:qpos + 3].copy()))

    return publish
