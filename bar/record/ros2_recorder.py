"""Record a running stack to MCAP in ROS 2 types (``ros2msg`` schemas, ``cdr`` encoding).

What ``ros2 bag`` and Foxglove read as they are:

=====================  ==========================  ======================================
topic                  type                        from
=====================  ==========================  ======================================
/lite/joint_states     sensor_msgs/JointState      the broadcaster, at most ``rate_hz``
/imu/data              sensor_msgs/Imu             the loop's IMU, at most ``rate_hz``
/control_mode          std_msgs/String             every ControlMode, as the bridge's JSON
/tf                    tf2_msgs/TFMessage          every moving MuJoCo body, ``tf_rate_hz``
/tf_static             tf2_msgs/TFMessage          every fixed body, once at the start
=====================  ==========================  ======================================

Frames are MuJoCo body names (``world`` is the root); each body's transform is relative to
its parent body. Timestamps (log, publish and header) are on the real epoch: the wall time
at which the stack's clock read 0, plus stack time — so a ``bar sim`` run that took 2 s of
wall time for 10 s of simulated time is stamped over 10 s from its start. Serialising is
mcap-ros2-support's; bar writes no CDR of its own.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from bar.errors import BarError
from bar.msgs import ControlMode, Imu, JointState
from bar.record.ros2_msgdefs import MSGDEFS
from bar.runtime.loop import ControlLoop
from bar.topics import CONTROL_MODE, IMU, JOINT_STATES

INSTALL_HINT = "pip install 'bar[ros2]'"


class Ros2RecordingError(BarError):
    """The ROS 2 recording cannot be written."""


def _stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw])


def body_transforms(model: Any, data: Any, bodies: list[int]) -> list[tuple[str, str, Any, Any]]:
    """(parent, child, translation xyz, rotation wxyz) of ``bodies`` relative to their parents."""
    import mujoco

    out = []
    for b in bodies:
        p = int(model.body_parentid[b])
        rot_p = data.xmat[p].reshape(3, 3)
        translation = rot_p.T @ (data.xpos[b] - data.xpos[p])
        inv = np.array(data.xquat[p]) * np.array([1.0, -1.0, -1.0, -1.0])
        rotation = _quat_mul(inv, data.xquat[b])
        out.append((mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, p) or "world",
                    mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body_{b}",
                    translation, rotation))
    return out


class Ros2McapRecorder:
    """Taps the bus and the loop like :class:`~bar.record.McapRecorder`; ``close()`` writes."""

    def __init__(self, path: str | Path, loop: ControlLoop, rate_hz: float = 100.0,
                 tf_rate_hz: float = 50.0) -> None:
        try:
            from mcap_ros2.writer import Writer
        except ImportError:
            raise Ros2RecordingError(f"recording in ROS 2 types needs mcap-ros2-support: "
                                     f"{INSTALL_HINT}") from None
        self.path = Path(path)
        self.loop = loop
        stack = loop.stack
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._stream = self.path.open("wb")
        except OSError as exc:
            raise Ros2RecordingError(f"cannot write the recording {self.path}: {exc}") from None
        self._writer = Writer(self._stream)
        self._schemas = {name: self._writer.register_msgdef(name, text)
                         for name, text in MSGDEFS.items()}
        self.epoch_ns = time.time_ns() - round(stack.clock.now() * 1e9)
        self._every = 1.0 / rate_hz
        self._tf_every = 1.0 / tf_rate_hz
        self._next: dict[str, float] = {}
        self._closed = False
        self.messages: dict[str, int] = {}
        hardware = stack.hardware
        self._model = getattr(hardware, "model", None)
        self._data = getattr(hardware, "data", None)
        self._moving: list[int] = []
        self._fixed: list[int] = []
        if self._model is not None:
            for b in range(1, self._model.nbody):
                (self._moving if self._model.body_jntnum[b] else self._fixed).append(b)
        stack.bus.tap(self._on_message)
        loop.after_write.append(self._on_tick)
        self._static_written = False

    # ------------------------------------------------------------ control thread
    def _write(self, topic: str, schema: str, message: dict[str, Any], ns: int) -> None:
        self._writer.write_message(topic, self._schemas[schema], message, log_time=ns,
                                   publish_time=ns)
        self.messages[topic] = self.messages.get(topic, 0) + 1

    def _due(self, topic: str, t: float, every: float) -> bool:
        if t < self._next.get(topic, 0.0):
            return False
        self._next[topic] = t + every
        return True

    def _on_message(self, topic: str, msg: Any) -> None:
        if self._closed:
            return
        t = self.loop.stack.clock.now()
        ns = self.epoch_ns + round(t * 1e9)
        header = {"stamp": _stamp(ns), "frame_id": ""}
        if isinstance(msg, JointState) and topic == JOINT_STATES.name:
            if self._due(topic, t, self._every):
                self._write(topic, "sensor_msgs/msg/JointState", {
                    "header": header, "name": list(msg.name),
                    "position": [float(v) for v in msg.position],
                    "velocity": [float(v) for v in msg.velocity],
                    "effort": [float(v) for v in msg.effort]}, ns)
        elif isinstance(msg, Imu) and topic == IMU.name:
            if self._due(topic, t, self._every):
                w, x, y, z = (float(v) for v in msg.orientation)
                av, la = msg.angular_velocity, msg.linear_acceleration
                self._write(topic, "sensor_msgs/msg/Imu", {
                    "header": {**header, "frame_id": "imu_link"},
                    "orientation": {"x": x, "y": y, "z": z, "w": w},
                    "orientation_covariance": [0.0] * 9,
                    "angular_velocity": dict(zip("xyz", map(float, av), strict=True)),
                    "angular_velocity_covariance": [0.0] * 9,
                    "linear_acceleration": dict(zip("xyz", map(float, la), strict=True)),
                    "linear_acceleration_covariance": [0.0] * 9}, ns)
        elif isinstance(msg, ControlMode) and topic == CONTROL_MODE.name:
            from bar.ros2.convert import control_mode_json

            self._write(topic, "std_msgs/msg/String", {"data": control_mode_json(msg)}, ns)

    def _tf(self, bodies: list[int], ns: int) -> dict[str, Any]:
        return {"transforms": [{
            "header": {"stamp": _stamp(ns), "frame_id": parent},
            "child_frame_id": child,
            "transform": {
                "translation": dict(zip("xyz", map(float, tr), strict=True)),
                "rotation": {"x": float(q[1]), "y": float(q[2]), "z": float(q[3]),
                             "w": float(q[0])}},
        } for parent, child, tr, q in body_transforms(self._model, self._data, bodies)]}

    def _on_tick(self, t: float) -> None:
        if self._closed or self._model is None:
            return
        ns = self.epoch_ns + round(t * 1e9)
        if not self._static_written:
            self._static_written = True
            self._write("/tf_static", "tf2_msgs/msg/TFMessage", self._tf(self._fixed, ns), ns)
        if self._moving and self._due("/tf", t, self._tf_every):
            self._write("/tf", "tf2_msgs/msg/TFMessage", self._tf(self._moving, ns), ns)

    def close(self) -> None:
        """Finish the file (idempotent)."""
        if self._closed:
            return
        self._closed = True
        if self._on_tick in self.loop.after_write:
            self.loop.after_write.remove(self._on_tick)
        self._writer.finish()
        self._stream.close()
