"""bar ↔ ROS 2 message conversion, with the real ROS 2 message classes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="needs the ros2 extra: pip install 'bar[ros2]'")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist
from sensor_msgs.msg import Imu, JointState, Joy
from std_msgs.msg import String

from bar.msgs import ControlMode, Header, SafetyStatus
from bar.msgs import Imu as BarImu
from bar.msgs import JointState as BarJointState
from bar.ros2 import convert
from bar.ros2.convert import DiagnosticArray as BarDiagnostics
from bar.ros2.convert import DiagnosticStatus as BarStatus
from bar.ros2.convert import Level

ROOT = Path(__file__).resolve().parents[3]


def test_joint_state_keeps_names_values_and_puts_the_stamp_on_the_epoch() -> None:
    msg = BarJointState(Header(1.25), ["a", "b"], np.array([0.1, -0.2]), np.array([1.0, 2.0]),
                        np.array([3.0, 4.0]))
    out = convert.joint_state(JointState, msg, epoch_ns=1_700_000_000_500_000_000)
    assert list(out.name) == ["a", "b"]
    np.testing.assert_allclose(out.position, [0.1, -0.2])
    np.testing.assert_allclose(out.effort, [3.0, 4.0])
    assert (out.header.stamp.sec, out.header.stamp.nanosec) == (1_700_000_001, 750_000_000)


def test_imu_quaternion_goes_from_w_first_to_ros_fields() -> None:
    msg = BarImu(Header(0.0), np.array([0.9, 0.1, 0.2, 0.3]), np.array([1.0, 2.0, 3.0]),
                 np.array([0.0, 0.0, 9.8]))
    out = convert.imu(Imu, msg, 0.0)
    q = out.orientation
    assert (q.w, q.x, q.y, q.z) == pytest.approx((0.9, 0.1, 0.2, 0.3))
    assert out.angular_velocity.z == pytest.approx(3.0)
    assert out.header.frame_id == "imu_link"


def test_control_mode_is_json_with_mode_controller_and_reason() -> None:
    mode = ControlMode(Header(2.0), "damping", "damping_controller", 0.5, "start_remote",
                       "standby not finished")
    data = json.loads(convert.control_mode(String, mode).data)
    assert data == {"mode": "damping", "controller": "damping_controller",
                    "time_in_state": 0.5, "refused_intent": "start_remote",
                    "reason": "standby not finished", "stamp": 2.0}


def test_joy_and_twist_from_ros() -> None:
    joy = Joy()
    joy.axes, joy.buttons = [0.5, -1.0], [1, 0, 1]
    bar_joy = convert.joy_from_ros(joy, 3.0)
    assert bar_joy.buttons == [1, 0, 1] and bar_joy.header.stamp == 3.0
    assert bar_joy.axes == pytest.approx([0.5, -1.0])
    twist = Twist()
    twist.linear.x, twist.angular.z = 0.4, -0.2
    bar_twist = convert.twist_from_ros(twist, 1.0)
    assert bar_twist is not None
    np.testing.assert_allclose(bar_twist.linear, [0.4, 0.0, 0.0])
    twist.angular.y = float("inf")
    assert convert.twist_from_ros(twist, 1.0) is None


def test_diagnostics_levels_names_and_values() -> None:
    array = BarDiagnostics(Header(1.0), [
        BarStatus("loop", Level.WARN, "2 overruns", {"rate_hz": 499.5}),
        convert.safety_diagnostic(SafetyStatus(Header(1.0), False, [], "tilt 0.9 rad")),
    ])
    out = convert.diagnostics(DiagnosticArray, DiagnosticStatus, KeyValue, array, 0.0, "robo")
    assert [s.name for s in out.status] == ["bar: loop", "bar: safety"]
    assert [s.level for s in out.status] == [b"\x01", b"\x02"]
    assert out.status[1].message == "tilt 0.9 rad"
    assert out.status[0].hardware_id == "robo"
    assert (out.status[0].values[0].key, out.status[0].values[0].value) == ("rate_hz", "499.5")


def test_bar_sim_ros2_without_rclpy_libraries_says_why_without_a_traceback() -> None:
    # The bootstrap guard set and LD_LIBRARY_PATH empty: rclpy's C extension cannot load.
    env = {"PATH": "/usr/bin:/bin", "_ROS_WHEELS_BOOTSTRAP_COMPLETE": "1", "LD_LIBRARY_PATH": ""}
    run = subprocess.run([sys.executable, "-m", "bar.cli.main", "sim", "--ros2", "--quiet",
                          "--duration", "0.1"], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=120)
    assert run.returncode == 1, run.stdout + run.stderr
    assert "rclpy is installed but its libraries do not load" in run.stderr
    assert "LD_LIBRARY_PATH lacks" in run.stderr
    assert "Traceback" not in run.stderr
