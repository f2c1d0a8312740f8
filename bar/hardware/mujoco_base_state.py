"""The simulated floating base's state for policy terms (:class:`~bar.policy.base_state.BaseState`).

A real robot needs a state estimator for the base's linear velocity; in MuJoCo it is ground
truth, published each tick while someone listens.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco

from bar.hardware.base import ExposesMujoco, Hardware
from bar.msgs import Header
from bar.policy.base_state import BaseState
from bar.topics import SIM_BASE_STATE
from bar.transport import Bus


def sim_base_state_hook(bus: Bus, hardware: Hardware | ExposesMujoco
                        ) -> Callable[[float], None] | None:
    """A tick hook publishing MuJoCo's floating base state, or None for other hardware."""
    if not isinstance(hardware, ExposesMujoco) or not hardware.floating:
        return None
    model, data = hardware.model, hardware.data
    body_id = model.body(hardware.base_body).id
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
