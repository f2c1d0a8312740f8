"""MuJoCo's floating base state, published for the policy terms that observe it."""

from __future__ import annotations

import math

import mujoco
import pytest

from bar.hardware.mujoco_base_state import sim_base_state_hook
from bar.policy.base_state import BaseState
from bar.topics import SIM_BASE_STATE
from bar.transport import Bus

FREE_BODY = """
<mujoco><worldbody><body name="base" pos="0 0 1"><freejoint/>
<geom size="0.1" mass="1"/></body></worldbody></mujoco>
"""


class _Sim:
    """What MujocoHardware exposes (:class:`ExposesMujoco`), on a real MuJoCo model."""

    def __init__(self) -> None:
        self.model = mujoco.MjModel.from_xml_string(FREE_BODY)
        self.data = mujoco.MjData(self.model)
        self.base_body = "base"
        self.floating = True


def test_sim_base_state_is_the_free_joints_velocity_in_the_base_frame() -> None:
    sim = _Sim()
    yaw = math.pi / 2
    sim.data.qpos[3:7] = [math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]
    sim.data.qvel[0:3] = [1.0, 0.0, 0.0]  # world +x
    mujoco.mj_forward(sim.model, sim.data)
    bus = Bus()
    got: list[BaseState] = []
    bus.subscribe(SIM_BASE_STATE.name, got.append)
    hook = sim_base_state_hook(bus, sim)
    assert hook is not None
    hook(0.5)
    assert got[0].header.stamp == 0.5
    # Facing +y, moving along world +x is moving to the base's right (−y).
    assert got[0].linear_velocity == pytest.approx([0.0, -1.0, 0.0], abs=1e-9)


def test_no_base_state_hook_for_a_fixed_base() -> None:
    sim = _Sim()
    sim.floating = False
    assert sim_base_state_hook(Bus(), sim) is None
