"""bar messages as ROS 2 messages, for recordings and the live view (``ros2msg`` + ``cdr``).

:func:`ros2_message` turns a bar message into the plain dict of its standard ROS 2 type
(``sensor_msgs/msg/JointState``, ``sensor_msgs/msg/Imu``, ``sensor_msgs/msg/Joy``,
``geometry_msgs/msg/Twist``, ``diagnostic_msgs/msg/DiagnosticArray``, and
``std_msgs/msg/String`` holding the ControlMode as the bridge's JSON); :class:`CdrEncoders`
serialises those dicts with mcap-ros2-support (the ``ros2`` extra), the reference encoding:
:mod:`bar.record.cdr_fast` writes the same bytes for these types with far less CPU, and is
what recordings and the live view use. Messages bar has no standard type for (MITCommand,
SafetyStatus, StandbyState) have none here, and stay bar's JSON channels.

Stamps are integer nanoseconds on the real epoch: ``epoch_ns`` (the wall time at which the
stack's clock read 0) plus the bar header's stack time.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from bar.errors import BarError
from bar.msgs import ControlMode, DiagnosticArray, Imu, JointState, Joy, Twist
from bar.record.ros2_msgdefs import MSGDEFS
from bar.ros2.convert import control_mode_json

INSTALL_HINT = "pip install 'bar[ros2]'"
ROS2_TYPE_OF: dict[type, str] = {
    JointState: "sensor_msgs/msg/JointState",
    Imu: "sensor_msgs/msg/Imu",
    Joy: "sensor_msgs/msg/Joy",
    Twist: "geometry_msgs/msg/Twist",
    DiagnosticArray: "diagnostic_msgs/msg/DiagnosticArray",
    ControlMode: "std_msgs/msg/String",
}
"""bar message class → the standard ROS 2 type it is recorded and served as."""
TF_TYPE = "tf2_msgs/msg/TFMessage"
IMU_FRAME = "imu_link"
LEVELS = (0, 1, 2, 3)
"""diagnostic_msgs/DiagnosticStatus levels OK, WARN, ERROR, STALE (a ``byte`` field)."""


class Ros2TypesUnavailable(BarError):
    """mcap-ros2-support (the ``ros2`` extra) is not installed."""


def ros_stamp(ns: int) -> dict[str, int]:
    """Nanoseconds since 1970 → builtin_interfaces/Time."""
    ns = max(0, ns)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def stamp_ns(seconds: float, epoch_ns: int) -> int:
    """Stack seconds → nanoseconds on the real epoch (added as integers: no float rounding)."""
    return epoch_ns + round(seconds * 1e9)


def _floats(values: Any) -> list[float]:
    return [float(v) for v in np.asarray(values, dtype=float).reshape(-1)]


def _header(msg: Any, epoch_ns: int, frame_id: str = "") -> dict[str, Any]:
    return {"stamp": ros_stamp(stamp_ns(msg.header.stamp, epoch_ns)),
            "frame_id": msg.header.frame_id or frame_id}


def _vector(values: Any) -> dict[str, float]:
    x, y, z = _floats(values)
    return {"x": x, "y": y, "z": z}


def ros2_message(msg: Any, epoch_ns: int) -> tuple[str, dict[str, Any]] | None:
    """(ROS 2 type, message dict) of a bar message, or None when it has no standard type."""
    if isinstance(msg, JointState):
        return ROS2_TYPE_OF[JointState], {
            "header": _header(msg, epoch_ns), "name": list(msg.name),
            "position": _floats(msg.position), "velocity": _floats(msg.velocity),
            "effort": _floats(msg.effort)}
    if isinstance(msg, Imu):
        w, x, y, z = _floats(msg.orientation)
        return ROS2_TYPE_OF[Imu], {
            "header": _header(msg, epoch_ns, IMU_FRAME),
            "orientation": {"x": x, "y": y, "z": z, "w": w},
            "orientation_covariance": [0.0] * 9,
            "angular_velocity": _vector(msg.angular_velocity),
            "angular_velocity_covariance": [0.0] * 9,
            "linear_acceleration": _vector(msg.linear_acceleration),
            "linear_acceleration_covariance": [0.0] * 9}
    if isinstance(msg, ControlMode):
        return ROS2_TYPE_OF[ControlMode], {"data": control_mode_json(msg)}
    if isinstance(msg, Joy):
        return ROS2_TYPE_OF[Joy], {"header": _header(msg, epoch_ns),
                                   "axes": [float(a) for a in msg.axes],
                                   "buttons": [int(b) for b in msg.buttons]}
    if isinstance(msg, Twist):
        return ROS2_TYPE_OF[Twist], {"linear": _vector(msg.linear),
                                     "angular": _vector(msg.angular)}
    if isinstance(msg, DiagnosticArray):
        return ROS2_TYPE_OF[DiagnosticArray], {"header": _header(msg, epoch_ns), "status": [{
            "level": LEVELS[int(s.level)], "name": f"bar: {s.name}", "message": s.message,
            "hardware_id": "", "values": [
                {"key": k, "value": f"{v:.6g}" if isinstance(v, float) and math.isfinite(v)
                 else str(v)} for k, v in s.values.items()]} for s in msg.status]}
    return None


def imu_transform(msg: Imu, epoch_ns: int, parent: str = "world") -> dict[str, Any]:
    """geometry_msgs/TransformStamped of the IMU frame: its orientation, at the origin.

    On hardware without a model this is the one frame bar knows: the IMU's attitude.
    """
    w, x, y, z = _floats(msg.orientation)
    return {"header": {"stamp": ros_stamp(stamp_ns(msg.header.stamp, epoch_ns)),
                       "frame_id": parent},
            "child_frame_id": msg.header.frame_id or IMU_FRAME,
            "transform": {"translation": {"x": 0.0, "y": 0.0, "z": 0.0},
                          "rotation": {"x": x, "y": y, "z": z, "w": w}}}


def tf_message(pairs: Sequence[tuple[str, str]], ns: int, translation: np.ndarray,
               rotation: np.ndarray) -> dict[str, Any]:
    """A tf2_msgs/TFMessage dict: ``pairs`` (parent, child frame) at ``translation`` (n × 3)
    and ``rotation`` (n × 4, a quaternion w, x, y, z as MuJoCo has it), stamped ``ns``."""
    stamp = ros_stamp(ns)
    return {"transforms": [
        {"header": {"stamp": stamp, "frame_id": parent}, "child_frame_id": child,
         "transform": {"translation": {"x": tx, "y": ty, "z": tz},
                       "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}}}
        for (parent, child), (tx, ty, tz), (qw, qx, qy, qz)
        in zip(pairs, np.asarray(translation, dtype=float).tolist(),
               np.asarray(rotation, dtype=float).tolist(), strict=True)]}


class CdrEncoders:
    """mcap-ros2-support's CDR serialisers of :data:`~bar.record.ros2_msgdefs.MSGDEFS`.

    Raises :class:`Ros2TypesUnavailable` when the ``ros2`` extra is missing.
    """

    def __init__(self) -> None:
        try:
            # The function mcap-ros2-support's own Writer serialises with (pinned 0.6.0): one
            # plain mcap Writer then owns the file, so bar's JSON and Foxglove's protobuf
            # channels sit beside the CDR ones.
            from mcap_ros2._dynamic import serialize_dynamic
        except ImportError:
            raise Ros2TypesUnavailable(f"ROS 2 typed channels need mcap-ros2-support: "
                                       f"{INSTALL_HINT}") from None
        self._encoders: dict[str, Callable[[Any], bytes]] = {
            name: serialize_dynamic(name, text)[name] for name, text in MSGDEFS.items()}

    def encode(self, ros_type: str, message: dict[str, Any]) -> bytes:
        """CDR bytes of ``message`` (a dict of ROS 2 type ``ros_type``)."""
        return self._encoders[ros_type](message)
