"""One gather from MjData's buffer reads what per-array indexing reads."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from bar.hardware import MujocoHardware
from bar.hardware.mujoco_gather import gatherer
from bar.validation import validate_path

CONFIG = Path(__file__).resolve().parents[3] / "configs/bar_lite.yaml"


def moving_hardware() -> MujocoHardware:
    report = validate_path(CONFIG)
    assert report.loaded is not None
    hw = MujocoHardware(report.loaded.config.hardware, report.loaded.robot.joint_limits(),
                        CONFIG.parent)
    rng = np.random.default_rng(3)
    hw.data.qvel[:] = rng.normal(size=hw.model.nv)
    hw.data.ctrl[:] = rng.normal(size=hw.model.nu)
    mujoco.mj_step(hw.model, hw.data, nstep=5)
    return hw


def test_the_flat_gather_and_the_per_array_gather_read_the_same_values() -> None:
    hw = moving_hardware()
    d = hw.data
    fields = [("qpos", hw._qpos_index), ("qvel", hw._dof_index),
              ("actuator_force", np.arange(hw.model.nu)), ("sensordata", np.arange(4)),
              ("xquat", 1 * 4 + np.arange(4))]
    expected = np.concatenate([d.qpos[hw._qpos_index], d.qvel[hw._dof_index],
                               d.actuator_force, d.sensordata[:4], d.xquat[1]])
    flat, split = np.zeros(len(expected)), np.zeros(len(expected))
    gather_flat, gather_split = gatherer(d, fields), gatherer(d, fields, flat=False)
    assert gather_flat.__name__ == "gather_flat", "MjData's fields are in one buffer"
    gather_flat(flat)
    gather_split(split)
    assert np.array_equal(flat, expected)
    assert np.array_equal(split, expected)


def test_read_fills_the_state_with_what_mujoco_holds() -> None:
    hw = moving_hardware()
    hw.read(0.25)
    s, d = hw.state, hw.data
    assert np.array_equal(s.position, d.qpos[hw._qpos_index])
    assert np.array_equal(s.velocity, d.qvel[hw._dof_index])
    assert np.array_equal(s.effort, d.actuator_force)
    assert s.stacked is not None and np.array_equal(s.stacked[1], s.velocity)
    assert np.array_equal(s.imu_angular_velocity, d.sensordata[4:7])  # bar_lite's gyro
    assert np.array_equal(s.imu_linear_acceleration, d.sensordata[7:10])
    assert len(s.last_update) == 0  # every joint is read every tick: none can be stale
