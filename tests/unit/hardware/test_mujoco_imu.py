"""The IMU from a model's own sensors, levelled at start when its site is mounted tilted."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from bar.control import JointLimits
from bar.hardware.mujoco_model import ModelError
from bar.hardware.mujoco_spec import MujocoHardwareSpec
from bar.safety import tilt_from_quaternion

# A floating box with an IMU site lying on its side (as Apptronik Apollo's does), and a
# second IMU on another body that must not be chosen.
MODEL = """
<mujoco>
  <worldbody>
    <body name="base" pos="0 0 1">
      <geom type="box" size="0.1 0.1 0.1" mass="1"/>
      <site name="imu" euler="90 0 0"/>
      <body name="arm" pos="0.2 0 0">
        <joint name="j" type="hinge" axis="0 1 0" range="-1 1"/>
        <geom type="sphere" size="0.03" mass="0.1"/>
        <site name="arm_imu"/>
      </body>
    </body>
  </worldbody>
  <sensor>
    <gyro name="arm_gyro" site="arm_imu"/>
    <framequat name="sideways" objtype="site" objname="imu"/>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="acc" site="imu"/>
  </sensor>
</mujoco>
"""
JOINTS = [JointLimits("j", -1.0, 1.0, 10.0, 5.0, 500.0, 50.0)]


def _hardware(tmp_path: Path, **fields: str):  # type: ignore[no-untyped-def]
    (tmp_path / "m.xml").write_text(MODEL)
    spec = MujocoHardwareSpec(model="m.xml", base="floating", **fields)
    return spec.create(JOINTS, tmp_path)


def _turn(hw, axis: tuple[float, float, float], angle: float) -> None:  # type: ignore[no-untyped-def]
    q = np.zeros(4)
    mujoco.mju_axisAngle2Quat(q, np.array(axis), angle)
    mujoco.mju_mulQuat(hw.data.qpos[3:7], q, hw.data.qpos[3:7].copy())
    mujoco.mj_forward(hw.model, hw.data)
    hw.read(0.0)


def test_the_base_bodys_sensors_are_found_by_type(tmp_path: Path) -> None:
    hw = _hardware(tmp_path)
    assert (hw.imu.orientation.name, hw.imu.gyro.name, hw.imu.accelerometer.name) == (
        "sideways", "gyro", "acc")


def test_a_sideways_imu_reads_upright_at_start_and_follows_the_base(tmp_path: Path) -> None:
    hw = _hardware(tmp_path)
    raw = hw.data.sensordata[hw.model.sensor("sideways").adr[0]:][:4]
    assert tilt_from_quaternion(*raw) == pytest.approx(np.pi / 2, abs=1e-3)
    hw.read(0.0)
    assert tilt_from_quaternion(*hw.state.imu_orientation) < 1e-6
    _turn(hw, (0.0, 0.0, 1.0), 1.0)  # a heading change is no tilt
    assert tilt_from_quaternion(*hw.state.imu_orientation) < 1e-6
    _turn(hw, (0.0, 1.0, 0.0), 0.4)  # then leaning, about either axis
    assert tilt_from_quaternion(*hw.state.imu_orientation) == pytest.approx(0.4, abs=1e-6)
    _turn(hw, (1.0, 0.0, 0.0), -0.2)
    z = np.zeros(3)
    mujoco.mju_rotVecQuat(z, np.array([0.0, 0.0, 1.0]), hw.data.qpos[3:7])
    assert tilt_from_quaternion(*hw.state.imu_orientation) == pytest.approx(
        float(np.arccos(z[2])), abs=1e-6)


def test_a_named_sensor_of_another_type_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ModelError, match="'gyro' is not a framequat"):
        _hardware(tmp_path, imu_orientation_sensor="gyro")
