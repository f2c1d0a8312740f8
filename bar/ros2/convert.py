"""bar messages ↔ standard ROS 2 messages (sensor_msgs, std_msgs, diagnostic_msgs, …).

Functions take the ROS message classes from :mod:`bar.ros2.env` (imported only when the
bridge starts). Stamps: a bar header's stamp is seconds on the stack's clock (simulated
time from 0 in ``bar sim``); the bridge passes ``epoch_ns`` = the wall time (ns since 1970) at
which that clock read 0, so ROS 2 stamps are on the real epoch.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from bar.msgs import (
    ControlMode,
    DiagnosticArray,
    DiagnosticStatus,
    Imu,
    JointState,
    Joy,
    Level,
    SafetyStatus,
    Twist,
)

ROS_LEVELS = (b"\x00", b"\x01", b"\x02", b"\x03")
"""diagnostic_msgs/DiagnosticStatus levels OK, WARN, ERROR, STALE as the byte field wants."""


def stamp(ros_time: Any, seconds: float, epoch_ns: int = 0) -> Any:
    """Fill a builtin_interfaces/Time: ``epoch_ns`` plus ``seconds`` on the stack's clock.

    Added in integer nanoseconds: a float of seconds since 1970 resolves only ~240 ns.
    """
    ns = max(0, epoch_ns + round(seconds * 1e9))
    ros_time.sec = ns // 1_000_000_000
    ros_time.nanosec = ns % 1_000_000_000
    return ros_time


def seconds_of(ros_time: Any) -> float:
    """A builtin_interfaces/Time as float seconds."""
    return float(ros_time.sec) + float(ros_time.nanosec) * 1e-9


def _floats(values: Any) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=float).reshape(-1)]


def joint_state(cls: Any, msg: JointState, epoch_ns: int) -> Any:
    """sensor_msgs/JointState."""
    out = cls()
    stamp(out.header.stamp, msg.header.stamp, epoch_ns)
    out.header.frame_id = msg.header.frame_id
    out.name = list(msg.name)
    out.position = _floats(msg.position)
    out.velocity = _floats(msg.velocity)
    out.effort = _floats(msg.effort)
    return out


def imu(cls: Any, msg: Imu, epoch_ns: int, frame_id: str = "imu_link") -> Any:
    """sensor_msgs/Imu; bar's quaternion is (w, x, y, z), ROS's fields are x, y, z, w.

    Covariances stay zero ("unknown") except that none is flagged unavailable: bar's IMU
    gives all three quantities.
    """
    out = cls()
    stamp(out.header.stamp, msg.header.stamp, epoch_ns)
    out.header.frame_id = msg.header.frame_id or frame_id
    w, x, y, z = _floats(msg.orientation)
    out.orientation.w, out.orientation.x, out.orientation.y, out.orientation.z = w, x, y, z
    av = _floats(msg.angular_velocity)
    out.angular_velocity.x, out.angular_velocity.y, out.angular_velocity.z = av
    la = _floats(msg.linear_acceleration)
    out.linear_acceleration.x, out.linear_acceleration.y, out.linear_acceleration.z = la
    return out


def control_mode_json(msg: ControlMode) -> str:
    """The ControlMode as the JSON text /control_mode (std_msgs/String) carries."""
    return json.dumps({
        "mode": msg.state,
        "controller": msg.active_controller,
        "time_in_state": round(float(msg.time_in_state), 6),
        "refused_intent": msg.last_refused_intent,
        "reason": msg.last_refusal_reason,
        "stamp": round(float(msg.header.stamp), 6),
    }, separators=(",", ":"))


def control_mode(cls: Any, msg: ControlMode) -> Any:
    """std_msgs/String holding :func:`control_mode_json`."""
    out = cls()
    out.data = control_mode_json(msg)
    return out


def joy_from_ros(msg: Any, now: float) -> Joy:
    """sensor_msgs/Joy → bar Joy, stamped ``now`` on the stack's clock (its arrival)."""
    from bar.msgs import Header

    return Joy(Header(now, str(msg.header.frame_id)), [float(a) for a in msg.axes],
               [int(b) for b in msg.buttons])


def twist_from_ros(msg: Any, now: float) -> Twist | None:
    """geometry_msgs/Twist → bar Twist stamped ``now``; None if a value is not finite."""
    from bar.msgs import Header

    linear = np.array([msg.linear.x, msg.linear.y, msg.linear.z], dtype=float)
    angular = np.array([msg.angular.x, msg.angular.y, msg.angular.z], dtype=float)
    if not (np.isfinite(linear).all() and np.isfinite(angular).all()):
        return None
    return Twist(Header(now), linear, angular)


def diagnostics(array_cls: Any, status_cls: Any, kv_cls: Any, msg: DiagnosticArray,
                epoch_ns: int, hardware_id: str) -> Any:
    """diagnostic_msgs/DiagnosticArray; each status is named ``bar: <component>``."""
    out = array_cls()
    stamp(out.header.stamp, msg.header.stamp, epoch_ns)
    for s in msg.status:
        st = status_cls()
        st.level = ROS_LEVELS[int(s.level)]
        st.name = f"bar: {s.name}"
        st.message = s.message
        st.hardware_id = hardware_id
        for key, value in s.values.items():
            kv = kv_cls()
            kv.key = key
            kv.value = f"{value:.6g}" if isinstance(value, float) and math.isfinite(value) \
                else str(value)
            st.values.append(kv)
        out.status.append(st)
    return out


def safety_diagnostic(status: SafetyStatus) -> Any:
    """The safety monitor's verdict as a bar DiagnosticStatus (for /diagnostics)."""
    return DiagnosticStatus("safety", Level.OK if status.ok else Level.ERROR,
                            status.message or ("ok" if status.ok else "fault"),
                            {"faults": float(len(status.faults))})
