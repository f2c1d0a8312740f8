"""`bar init` takes gains, gain limits and the IMU from the real model, where it has them."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from robot_models import init, yaml_vector

from bar.hardware import MujocoHardware
from bar.runtime.stack import make_hardware
from bar.safety import tilt_from_quaternion
from bar.validation import validate_path


def _servo_gains(model_file: Path) -> tuple[dict[str, float], dict[str, float]]:
    """kp and kv of each joint's position actuator, straight from the compiled model."""
    model = mujoco.MjModel.from_xml_path(str(model_file))
    kp, kv = {}, {}
    for a in range(model.nu):
        joint = model.joint(int(model.actuator_trnid[a, 0])).name
        kp[joint] = -float(model.actuator_biasprm[a, 1])
        kv[joint] = -float(model.actuator_biasprm[a, 2])
    return kp, kv


def _joint_names(text: str) -> list[str]:
    line = next(ln for ln in text.splitlines() if "joints: &joints" in ln)
    return [n.strip() for n in line.split("[", 1)[1].rsplit("]", 1)[0].split(",")]


@pytest.fixture(scope="module")
def t1(menagerie: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, str]:
    scene = menagerie / "booster_t1" / "scene.xml"
    robot = tmp_path_factory.mktemp("t1") / "t1.yaml"
    made = init(scene, robot)
    return scene, robot, made.stdout


def test_gains_come_from_the_models_position_actuators(t1: tuple[Path, Path, str]) -> None:
    scene, robot, stdout = t1
    text = robot.read_text()
    kp, kv = _servo_gains(scene)
    names = _joint_names(text)
    assert np.allclose(yaml_vector(text, "target_stiffness"), [kp[n] for n in names], rtol=1e-3)
    assert np.allclose(yaml_vector(text, "target_damping"), [kv[n] for n in names], rtol=1e-3)
    assert f"gains: {len(names)} joint(s) from the model's position actuators" in stdout


def test_a_model_with_torque_motors_gets_inertia_gains(menagerie: Path, tmp_path: Path) -> None:
    made = init(menagerie / "unitree_h1" / "scene.xml", tmp_path / "h1.yaml")
    assert "gains: 0 joint(s) from the model's position actuators, 19 from their inertia" \
        in made.stdout


def test_gain_limits_are_the_motor_range_so_a_real_policys_gains_validate(
    t1: tuple[Path, Path, str]
) -> None:
    _, robot, _ = t1
    text = robot.read_text()
    assert "stiffness_limit: 500\n" in text and "damping_limit: 50\n" in text
    # A real T1 locomotion policy runs its legs at 200 N m/rad.
    n = len(_joint_names(text))
    policy = text.replace(
        next(ln for ln in text.splitlines() if ln.strip().startswith("stiffness:")),
        "        stiffness: [" + ", ".join(["200"] * n) + "]",
    )
    edited = robot.with_name("t1_policy.yaml")  # beside it: same model and chart paths
    edited.write_text(policy)
    report = validate_path(edited)
    assert report.problems == [], report.problems


def test_the_imu_is_the_models_framequat_gyro_and_accelerometer(
    t1: tuple[Path, Path, str]
) -> None:
    _, robot, stdout = t1
    assert "IMU: orientation 'orientation', gyro 'angular-velocity', accelerometer " \
        "'linear-acceleration'" in stdout
    report = validate_path(robot)
    assert report.loaded is not None
    hardware = make_hardware(report.loaded)
    assert isinstance(hardware, MujocoHardware)
    hardware.read(0.0)
    assert tilt_from_quaternion(*hardware.state.imu_orientation) < 1e-6, "upright at start"
    data = hardware.data
    # Lean the base 0.3 rad about the world's x axis, turning about z at 0.5 rad/s.
    lean = np.zeros(4)
    mujoco.mju_axisAngle2Quat(lean, np.array([1.0, 0.0, 0.0]), 0.3)
    mujoco.mju_mulQuat(data.qpos[3:7], lean, data.qpos[3:7].copy())
    data.qvel[3:6] = [0.0, 0.0, 0.5]
    mujoco.mj_forward(hardware.model, data)
    hardware.read(0.0)
    state, model = hardware.state, hardware.model
    assert tilt_from_quaternion(*state.imu_orientation) == pytest.approx(0.3, abs=0.02)
    gyro = model.sensor("angular-velocity")
    assert np.array_equal(state.imu_angular_velocity,
                          data.sensordata[gyro.adr[0]:gyro.adr[0] + 3])
    assert abs(float(np.linalg.norm(state.imu_angular_velocity)) - 0.5) < 1e-6
    acc = model.sensor("linear-acceleration")
    assert np.array_equal(state.imu_linear_acceleration,
                          data.sensordata[acc.adr[0]:acc.adr[0] + 3])
    assert np.linalg.norm(state.imu_linear_acceleration) > 9.0  # gravity, measured


def test_the_imu_site_on_the_base_body_is_preferred(menagerie: Path, tmp_path: Path) -> None:
    # Menagerie's G1 has two IMUs (pelvis and torso), gyros and accelerometers only.
    made = init(menagerie / "unitree_g1" / "scene.xml", tmp_path / "g1.yaml")
    assert "gyro 'imu-pelvis-angular-velocity', accelerometer " \
        "'imu-pelvis-linear-acceleration'" in made.stdout
    assert "orientation: the base body's" in made.stdout


def test_a_named_imu_sensor_the_model_lacks_is_a_clear_error(
    t1: tuple[Path, Path, str]
) -> None:
    _, robot, _ = t1
    named = robot.with_name("t1_named_imu.yaml")
    named.write_text(robot.read_text().replace(
        "  base: floating", "  base: floating\n  imu_gyro_sensor: imu_gyro"))
    report = validate_path(named)
    message = " ".join(str(p) for p in report.problems)
    assert "'imu_gyro' is not in the model" in message and "angular-velocity" in message


def test_a_model_on_euler_is_switched_to_implicitfast(mjlab_robots: Path,
                                                       tmp_path: Path) -> None:
    # mjlab's G1 has no <option>: Euler, which would integrate the MIT damping explicitly
    # and shake its light arm joints past 20 rad/s in damping (velocity faults, LOAD refused).
    robot = tmp_path / "g1.yaml"
    made = init(mjlab_robots / "unitree_g1" / "xmls" / "g1.xml", robot)
    assert "integrator: implicitfast" in robot.read_text()
    assert "implicitfast instead of the model's Euler" in made.stdout
    report = validate_path(robot)
    assert report.loaded is not None
    hardware = make_hardware(report.loaded)
    assert isinstance(hardware, MujocoHardware)
    assert hardware.model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
