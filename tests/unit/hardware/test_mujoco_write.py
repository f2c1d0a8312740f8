"""``MujocoHardware.write`` loads the MIT law into the actuators, and skips a repeated load
only while the actuators still hold it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from bar.control.interfaces import DAMPING, EFFORT, POSITION, STIFFNESS, VELOCITY
from bar.errors import HardwareError
from bar.hardware import MujocoHardware
from bar.validation import validate_path

CONFIG = Path(__file__).resolve().parents[3] / "configs/bar_lite.yaml"


@pytest.fixture(scope="module")
def hardware() -> MujocoHardware:
    report = validate_path(CONFIG)
    assert report.loaded is not None
    return MujocoHardware(report.loaded.config.hardware, report.loaded.robot.joint_limits(),
                          CONFIG.parent)


def commands(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    table = np.zeros((n, 5))
    table[:, POSITION] = rng.uniform(-0.5, 0.5, n)
    table[:, VELOCITY] = rng.uniform(-1, 1, n)
    table[:, EFFORT] = rng.uniform(-2, 2, n)
    table[:, STIFFNESS] = rng.uniform(10, 50, n)
    table[:, DAMPING] = rng.uniform(0.5, 2, n)
    return table


def assert_loaded(hw: MujocoHardware, table: np.ndarray) -> None:
    """The actuators hold ctrl = kp q* + kd dq* + tau and bias = (·, −kp, −kd)."""
    kp, kd = table[:, STIFFNESS], table[:, DAMPING]
    expected = kp * table[:, POSITION] + kd * table[:, VELOCITY] + table[:, EFFORT]
    np.testing.assert_allclose(hw.data.ctrl, expected, rtol=1e-12)
    np.testing.assert_array_equal(hw.model.actuator_biasprm[:, 1], -kp)
    np.testing.assert_array_equal(hw.model.actuator_biasprm[:, 2], -kd)


def test_a_changed_command_is_loaded_and_a_repeated_one_is_still_held(
    hardware: MujocoHardware,
) -> None:
    n = len(hardware.joint_names)
    table = commands(n, 1)
    hardware.write(table, 0.0)
    assert_loaded(hardware, table)
    hardware.step(0.002)
    hardware.write(table, 0.002)  # the same values: MuJoCo still holds them
    assert_loaded(hardware, table)
    table[3, POSITION] += 0.1  # one value of one joint changes, in place
    hardware.write(table, 0.004)
    assert_loaded(hardware, table)
    other = commands(n, 2)  # another table object
    hardware.write(other, 0.006)
    assert_loaded(hardware, other)


def test_after_stop_zeroed_the_actuators_the_same_command_is_loaded_again(
    hardware: MujocoHardware,
) -> None:
    table = commands(len(hardware.joint_names), 3)
    hardware.write(table, 0.0)
    hardware.stop()
    assert not hardware.data.ctrl.any() and not hardware.model.actuator_biasprm[:, 1:3].any()
    hardware.write(table, 0.002)
    assert_loaded(hardware, table)


def test_a_non_finite_command_is_always_loaded(hardware: MujocoHardware) -> None:
    table = commands(len(hardware.joint_names), 4)
    table[0, EFFORT] = np.nan
    hardware.write(table, 0.0)
    hardware.data.ctrl[:] = 0.0  # were NaN ever taken for "unchanged", this would stay
    hardware.write(table, 0.002)
    assert np.isnan(hardware.data.ctrl[0])
    table[0, EFFORT] = 0.0
    hardware.write(table, 0.004)
    assert_loaded(hardware, table)


def test_a_command_table_of_the_wrong_shape_is_refused(hardware: MujocoHardware) -> None:
    with pytest.raises(HardwareError, match="shape"):
        hardware.write(np.zeros((len(hardware.joint_names) - 1, 5)), 0.0)
