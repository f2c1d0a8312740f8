"""Joint ↔ motor conversion, motor presets, and the mit_can section's checks."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from pydantic import ValidationError

from bar.control.interfaces import DAMPING, EFFORT, POSITION, STIFFNESS, VELOCITY
from bar.control.limits import JointLimits
from bar.hardware.mit.codec import ReplyFormat
from bar.hardware.mit.mapping import MotorMap
from bar.hardware.mit.motors import PRESETS
from bar.hardware.mit.spec import MitCanHardwareSpec

ISSUE_MODELS = ["AK80-9", "AK10-9", "AK70-10", "AK60-6", "AK80-64", "DM4310", "DM4340",
                "DM6006", "DM8006", "DM8009", "DM10010L"]


def joints(n: int, effort: float = 10.0, velocity: float = 20.0) -> list[JointLimits]:
    return [JointLimits(f"j{i}", -2.0, 2.0, velocity, effort, 100.0, 2.0) for i in range(n)]


def motor(i: int, **kw: Any) -> dict[str, Any]:
    return {"joint": f"j{i}", "bus": "can0", "can_id": i + 1, "model": "DM8009"} | kw


def spec(motors: list[dict[str, Any]], **kw: Any) -> MitCanHardwareSpec:
    return MitCanHardwareSpec(interface="virtual", motors=motors, **kw)


def messages(s: MitCanHardwareSpec, n: int, rate: float = 500.0, **kw: Any) -> list[str]:
    return [m for _, m in s.problems(joints(n, **kw), None, rate)]  # type: ignore[arg-type]


def test_every_model_the_issue_names_is_a_preset_with_a_source() -> None:
    for name in ISSUE_MODELS:
        m = PRESETS[name]
        assert m.source and m.position_max > 0 and m.kp_max == 500 and m.kd_max == 5
        assert m.reply_format is (ReplyFormat.DAMIAO if name.startswith("DM")
                                  else ReplyFormat.CUBEMARS)


def test_joint_to_motor_and_back_with_direction_offset_and_gear() -> None:
    s = spec([motor(0, direction=-1, zero_offset=0.3, gear_ratio=2.0),
              motor(1, zero_offset=-0.1), motor(2, direction=-1, gear_ratio=0.8)])
    motors, problems = s.resolve(joints(3))
    assert problems == []
    m = MotorMap(motors)
    cmd = np.array([[0.5, 1.0, 2.0, 40.0, 1.0],
                    [-0.2, -3.0, -1.5, 10.0, 0.5],
                    [1.0, 0.25, 3.0, 8.0, 0.2]])
    p, v, kp, kd, t = (a.copy() for a in m.commands_to_motor(cmd))
    assert p[0] == pytest.approx(-1 * 2.0 * 0.5 + 0.3)
    assert v[0] == pytest.approx(-2.0)
    assert kp[0] == pytest.approx(10.0) and kd[0] == pytest.approx(0.25)
    assert t[0] == pytest.approx(-1.0)
    assert np.allclose(m.commands_to_joint(p, v, kp, kd, t), cmd)
    # The MIT law means the same in both spaces: tau_joint = d·g·tau_motor.
    q, dq = np.array([0.1, 0.3, -0.4]), np.array([0.5, -1.0, 2.0])
    tau_joint = (cmd[:, STIFFNESS] * (cmd[:, POSITION] - q)
                 + cmd[:, DAMPING] * (cmd[:, VELOCITY] - dq) + cmd[:, EFFORT])
    qm, dqm, _ = m.state_to_motor(q, dq, np.zeros(3))
    tau_motor = kp * (p - qm) + kd * (v - dqm) + t
    assert np.allclose(m.direction * m.gear * tau_motor, tau_joint)
    pos, vel, eff = np.zeros(3), np.zeros(3), np.zeros(3)
    m.state_to_joint(np.arange(3), qm, dqm, tau_motor, pos, vel, eff)
    assert np.allclose(pos, q) and np.allclose(vel, dq) and np.allclose(eff, tau_joint)


def test_ranges_are_overridable_per_motor_and_per_model() -> None:
    s = spec([motor(0, torque_max=40.0), motor(1, model="MyDM"), motor(2)],
             models={"DM8009": {"velocity_max": 40.0},
                     "MyDM": {"base": "DM4340", "torque_max": 30.0}})
    motors, problems = s.resolve(joints(3, velocity=5.0))
    assert problems == []
    assert motors[0].model.torque_max == 40.0 and motors[0].model.velocity_max == 40.0
    assert motors[1].model.torque_max == 30.0 and motors[1].model.velocity_max == 8.0
    assert motors[1].model.reply_format is ReplyFormat.DAMIAO
    assert motors[2].model.velocity_max == 40.0 and motors[2].model.torque_max == 54.0


def test_a_new_model_needs_its_figures() -> None:
    with pytest.raises(ValidationError, match="needs reply_format, position_max"):
        spec([motor(0, model="X1")], models={"X1": {"torque_max": 3.0}})
    s = spec([motor(0, model="X1")], models={"X1": {
        "reply_format": "mit6", "position_max": 12.5, "velocity_max": 30.0, "kp_max": 500.0,
        "kd_max": 5.0, "torque_max": 20.0}})
    assert messages(s, 1) == []


def test_unknown_model_names_the_known_ones() -> None:
    (msg,) = messages(spec([motor(0, model="DM8008")]), 1)
    assert "unknown motor model 'DM8008'" in msg and "did you mean" in msg and "DM10010L" in msg


def test_two_motors_with_one_id_on_a_bus() -> None:
    found = messages(spec([motor(0), motor(1, can_id=1)]), 2)
    assert any("can_id 0x01 on can0 is already motors[0]'s" in m for m in found)
    assert messages(spec([motor(0), motor(1, can_id=1, bus="can1")]), 2) == []


def test_replies_that_cannot_be_told_apart() -> None:
    # Damiao identifies itself by the low nibble only: 0x02 and 0x12 on one master id clash.
    found = messages(spec([motor(0, can_id=0x02, reply_id=0x40),
                           motor(1, can_id=0x12, reply_id=0x40)]), 2)
    assert any("cannot be told from motors[0]'s" in m for m in found)
    found = messages(spec([motor(0, can_id=0x01), motor(1, can_id=0x11)]), 2)
    assert any("reply_id 0x11 is the can_id of motors[1]" in m for m in found)


def test_ids_out_of_range() -> None:
    with pytest.raises(ValidationError, match="can_id"):
        spec([motor(0, can_id=0)])
    with pytest.raises(ValidationError, match="can_id"):
        spec([motor(0, can_id=0x800)])
    (msg,) = messages(spec([motor(0, can_id=0x120, model="AK80-9")]), 1)
    assert "does not fit in byte 0" in msg


def test_every_joint_needs_exactly_one_motor_of_a_robot_joint() -> None:
    found = messages(spec([motor(0), motor(0, can_id=5), motor(7)]), 2)
    assert any("joint j0 already has motors[0]" in m for m in found)
    assert any("'j7' is not a robot joint" in m for m in found)
    assert any("no motor drives j1" in m for m in found)


def test_joint_limits_must_fit_the_motor_ranges() -> None:
    found = messages(spec([motor(0, gear_ratio=7.0)]), 1, effort=60.0)
    assert any("motor positions" in m and "outside ±12.5" in m for m in found)
    assert any("velocity_limit 20 is 140 rad/s" in m for m in found)
    found = messages(spec([motor(0)]), 1, effort=60.0)
    assert any("effort_limit 60 is 60 N m at the motor, above DM8009's torque_max 54" in m
               for m in found)


def test_timing_and_bus_load() -> None:
    s = spec([motor(i) for i in range(5)], reply_window_ms=2.5, reply_timeout_ms=3.0)
    found = messages(s, 5)
    assert any("reply_window_ms 2.5 does not fit in the control period of 2 ms" in m
               for m in found)
    assert any("shorter than two control periods" in m for m in found)
    assert not any("frames/s" in m for m in found)
    found = messages(spec([motor(i) for i in range(9)]), 9)
    (load,) = [m for m in found if "frames/s" in m]
    assert "bus can0 carries 9 motors at 500 Hz: 9,000 frames/s" in load
    assert messages(spec([motor(i) for i in range(9)]), 9, rate=250.0) == []


def test_unknown_interface_and_bitrate() -> None:
    with pytest.raises(ValidationError, match="did you mean 'socketcan'"):
        MitCanHardwareSpec(interface="sockcan", motors=[motor(0)])
    with pytest.raises(ValidationError, match="bitrate"):
        MitCanHardwareSpec(bitrate=2_000_000, motors=[motor(0)])
    with pytest.raises(ValidationError, match="unknown python-can interface"):
        MitCanHardwareSpec(channels={"can0": {"interface": "nope"}}, motors=[motor(0)])
