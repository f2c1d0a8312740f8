"""Precompiled CDR encoders of the recorded ROS 2 types: the same bytes for much less CPU.

mcap-ros2-support's encoder (:class:`~bar.record.ros2_types.CdrEncoders`) walks the parsed
message definition field by field for every message, one ``struct.pack`` call and one
coercion per number: ~0.4–0.7 ms of CPU for the CDR of each 100 Hz set of bar_lite's
messages (a JointState, an Imu, a Twist, the ControlMode and a /tf of 23 bodies), as much
as free-running ``bar sim`` takes to tick through those 10 ms. The encoders here know each
type's layout in advance and pack bar's messages straight from their numpy arrays: the
constant parts (a JointState's names, a /tf's frame names and the padding between them)
are encoded once per channel, the numbers go in with one ``tobytes``, one ``Struct.pack``
or one numpy assignment per message: ~7× less CPU for the set, /tf's pose arithmetic
included (bench/record.py; docs/performance.md "Recording").

They produce byte for byte what mcap-ros2-support's encoder produces from
:func:`~bar.record.ros2_types.ros2_message`'s dicts (``tests/unit/record/test_cdr_fast.py``
checks it on generated messages), and raise where it raises (a stamp past 2038 does not
fit ``int32 sec``: ``struct.error``; a Joy axis beyond float32: ``OverflowError``).

The CDR rules they follow (XCDR1, little endian, as ROS 2 writes it): a four-byte
encapsulation header ``00 01 00 00``, then every primitive aligned to its own size counted
from the end of that header; a string is its ``uint32`` length including a NUL, its UTF-8
bytes and the NUL; a sequence is its ``uint32`` length and its elements (an empty float64
sequence has no padding after its length: nothing is aligned for no element).

:class:`Ros2Encoders` is what the recording file and the live view use: these encoders for
the types they cover, mcap-ros2-support's for anything else.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from bar.msgs import ControlMode, DiagnosticArray, Imu, JointState, Joy, Twist
from bar.record.ros2_types import (
    IMU_FRAME,
    ROS2_TYPE_OF,
    TF_TYPE,
    CdrEncoders,
    ros2_message,
    ros_stamp,
    stamp_ns,
    tf_message,
)
from bar.ros2.convert import control_mode_json

HEADER = b"\x00\x01\x00\x00"
"""The CDR encapsulation header: CDR_LE, no options."""
_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
_F64 = np.dtype("<f8")
_PAD = (b"", b"\x00", b"\x00\x00", b"\x00\x00\x00", b"\x00\x00\x00\x00",
        b"\x00" * 5, b"\x00" * 6, b"\x00" * 7)
_IMU_FLOATS = struct.Struct("<4d72x3d72x3d72x")
"""Orientation (x, y, z, w), 9 zero covariances, angular velocity, 9 zeros, linear
acceleration, 9 zeros: an Imu after its header, which :class:`ImuEncoder` pads to 8."""
_TWIST = struct.Struct("<6d")
_CACHE_LIMIT = 256
"""Constant parts remembered per encoder (joint name lists, frame names); beyond it the
cache starts again (a recording has a handful)."""


def _pad(offset: int, size: int) -> bytes:
    """Zeros that align body ``offset`` (counted after :data:`HEADER`) to ``size``."""
    return _PAD[-offset % size]


class _Body:
    """A CDR body being put together from byte strings, with its offset for alignment."""

    __slots__ = ("offset", "parts")

    def __init__(self) -> None:
        self.parts: list[bytes] = [HEADER]
        self.offset = 0

    def add(self, data: bytes) -> None:
        self.parts.append(data)
        self.offset += len(data)

    def align(self, size: int) -> None:
        pad = -self.offset % size
        if pad:
            self.add(_PAD[pad])

    def uint32(self, value: int) -> None:
        self.align(4)
        self.add(_U32.pack(value))

    def string(self, value: str) -> None:
        data = str(value).encode("utf-8")  # str(): the generic encoder's coercion
        self.uint32(len(data) + 1)
        self.add(data + b"\x00")

    def data(self) -> bytes:
        return b"".join(self.parts)


def _time(ns: int) -> bytes:
    """builtin_interfaces/Time of epoch nanoseconds (clamped at 0 as ``ros_stamp`` does)."""
    stamp = ros_stamp(ns)
    return _TIME.pack(stamp["sec"], stamp["nanosec"])


def _string(value: str, offset: int) -> bytes:
    """A CDR string written at body ``offset`` (its padding first)."""
    data = str(value).encode("utf-8")
    return _pad(offset, 4) + _U32.pack(len(data) + 1) + data + b"\x00"


class JointStateEncoder:
    """sensor_msgs/msg/JointState: the frame and the names are packed once per name list,
    the three float64 arrays appended with their lengths and alignment."""

    def __init__(self) -> None:
        self._prefix: dict[tuple[str, tuple[str, ...]], bytes] = {}

    def _names(self, frame_id: str, names: Sequence[str]) -> bytes:
        key = (frame_id, tuple(names))
        prefix = self._prefix.get(key)
        if prefix is None:
            offset = 8  # after the stamp
            parts = [_string(frame_id, offset)]
            offset += len(parts[-1])
            parts.append(_pad(offset, 4) + _U32.pack(len(names)))
            offset += len(parts[-1])
            for name in names:
                parts.append(_string(name, offset))
                offset += len(parts[-1])
            prefix = b"".join(parts)
            if len(self._prefix) >= _CACHE_LIMIT:
                self._prefix.clear()
            self._prefix[key] = prefix
        return prefix

    def __call__(self, msg: JointState, epoch_ns: int) -> bytes:
        """The CDR of ``msg`` stamped on ``epoch_ns``."""
        parts = [HEADER, _time(stamp_ns(msg.header.stamp, epoch_ns)),
                 self._names(msg.header.frame_id or "", msg.name)]
        offset = 8 + len(parts[2])
        for values in (msg.position, msg.velocity, msg.effort):
            array = np.asarray(values, dtype=float).reshape(-1)
            head = _pad(offset, 4) + _U32.pack(array.size)
            offset += len(head)
            parts.append(head)
            if array.size:
                pad = _pad(offset, 8)
                data = array.astype(_F64, copy=False).tobytes()
                parts.append(pad)
                parts.append(data)
                offset += len(pad) + len(data)
        return b"".join(parts)


class ImuEncoder:
    """sensor_msgs/msg/Imu: a fixed layout after the frame name (zero covariances)."""

    def __init__(self) -> None:
        self._frames: dict[str, bytes] = {}

    def __call__(self, msg: Imu, epoch_ns: int) -> bytes:
        """The CDR of ``msg`` stamped on ``epoch_ns``; ``imu_link`` when it names no frame."""
        frame_id = msg.header.frame_id or IMU_FRAME
        frame = self._frames.get(frame_id)
        if frame is None:
            frame = _string(frame_id, 8)
            frame += _pad(8 + len(frame), 8)  # the orientation's float64s
            if len(self._frames) >= _CACHE_LIMIT:
                self._frames.clear()
            self._frames[frame_id] = frame
        w, x, y, z = np.asarray(msg.orientation, dtype=float).reshape(-1).tolist()
        ax, ay, az = np.asarray(msg.angular_velocity, dtype=float).reshape(-1).tolist()
        lx, ly, lz = np.asarray(msg.linear_acceleration, dtype=float).reshape(-1).tolist()
        return (HEADER + _time(stamp_ns(msg.header.stamp, epoch_ns)) + frame
                + _IMU_FLOATS.pack(x, y, z, w, ax, ay, az, lx, ly, lz))


def _twist(msg: Twist, epoch_ns: int) -> bytes:
    """geometry_msgs/msg/Twist: six float64 (it has no header)."""
    lx, ly, lz = np.asarray(msg.linear, dtype=float).reshape(-1).tolist()
    ax, ay, az = np.asarray(msg.angular, dtype=float).reshape(-1).tolist()
    return HEADER + _TWIST.pack(lx, ly, lz, ax, ay, az)


def _control_mode(msg: ControlMode, epoch_ns: int) -> bytes:
    """std_msgs/msg/String holding the ControlMode as the bridge's JSON."""
    return HEADER + _string(control_mode_json(msg), 0)


def _joy(msg: Joy, epoch_ns: int) -> bytes:
    """sensor_msgs/msg/Joy: float32 axes, int32 buttons (struct's range checks, as the
    generic encoder's)."""
    body = _Body()
    body.add(_time(stamp_ns(msg.header.stamp, epoch_ns)))
    body.string(msg.header.frame_id or "")
    axes = [float(a) for a in msg.axes]
    buttons = [int(b) for b in msg.buttons]
    body.uint32(len(axes))
    body.add(struct.pack(f"<{len(axes)}f", *axes))  # 4-aligned after the length
    body.uint32(len(buttons))
    body.add(struct.pack(f"<{len(buttons)}i", *buttons))
    return body.data()


def _diagnostics(msg: DiagnosticArray, epoch_ns: int) -> bytes:
    """diagnostic_msgs/msg/DiagnosticArray, the values formatted as :func:`ros2_message`."""
    typed = ros2_message(msg, epoch_ns)  # the strings exactly as the generic way has them
    assert typed is not None
    body = _Body()
    message = typed[1]
    body.add(_time(stamp_ns(msg.header.stamp, epoch_ns)))
    body.string(message["header"]["frame_id"])
    body.uint32(len(message["status"]))
    for status in message["status"]:
        body.add(struct.pack("<B", status["level"]))
        body.string(status["name"])
        body.string(status["message"])
        body.string(status["hardware_id"])
        body.uint32(len(status["values"]))
        for value in status["values"]:
            body.string(value["key"])
            body.string(value["value"])
    return body.data()


class TfEncoder:
    """tf2_msgs/msg/TFMessage of a fixed list of (parent, child) frames.

    The whole message is laid out once: a template with every frame name and padding in
    place, and where each transform's stamp and seven float64 go. A message is the
    template with the stamp and the poses written in by numpy (one assignment each).
    """

    def __init__(self, pairs: Sequence[tuple[str, str]]) -> None:
        self.size = len(pairs)
        parts = [HEADER, _U32.pack(self.size)]
        offset = 4
        stamps: list[int] = []
        floats: list[int] = []
        for parent, child in pairs:
            stamps.append(offset // 4)  # 4-aligned: after the count, or after float64s
            parts.append(bytes(8))
            offset += 8
            for name in (parent, child):
                parts.append(_string(name, offset))
                offset += len(parts[-1])
            parts.append(_pad(offset, 8))
            offset += len(parts[-1])
            floats.append(offset // 8)
            parts.append(bytes(56))
            offset += 56
        self._template = b"".join(parts)
        self._stamps = np.asarray(stamps, dtype=np.intp)[:, None] + np.arange(2)
        self._floats = np.asarray(floats, dtype=np.intp)[:, None] + np.arange(7)

    def __call__(self, ns: int, translation: np.ndarray, rotation: np.ndarray) -> bytes:
        """The message stamped ``ns``: row i is pair i's ``translation`` (x, y, z) and
        ``rotation`` (a quaternion w, x, y, z, as MuJoCo has it)."""
        if not self.size:  # no header, no stamp (and none to overflow)
            return self._template
        stamp = np.frombuffer(_time(ns), dtype="<u4")
        buffer = bytearray(self._template)
        body = memoryview(buffer)[4:]
        np.frombuffer(body, dtype="<u4")[self._stamps] = stamp
        values = np.empty((self.size, 7))  # not kept: two threads may share an encoder
        values[:, 0:3] = translation
        values[:, 3:6] = rotation[:, 1:4]
        values[:, 6] = rotation[:, 0]
        np.frombuffer(body, dtype=_F64)[self._floats] = values
        body.release()
        return bytes(buffer)


class Ros2Encoders:
    """The CDR of bar messages: the fast encoders above for the types they cover, else
    mcap-ros2-support's (``generic``) from :func:`ros2_message`'s dict.

    ``fast=False`` uses the generic encoder for everything (the benchmark's other side).
    """

    def __init__(self, generic: CdrEncoders, fast: bool = True) -> None:
        self.generic = generic
        self.fast = fast
        self._by_type: dict[type, Callable[[Any, int], bytes]] = {
            JointState: JointStateEncoder(), Imu: ImuEncoder(), Twist: _twist,
            ControlMode: _control_mode, Joy: _joy, DiagnosticArray: _diagnostics,
        } if fast else {}
        self._tf: dict[tuple[tuple[str, str], ...], TfEncoder] = {}

    def message(self, msg: Any, epoch_ns: int) -> tuple[str, bytes] | None:
        """(ROS 2 type, CDR) of bar message ``msg``, or None when it has no standard type."""
        encoder = self._by_type.get(type(msg))
        if encoder is not None:
            return ROS2_TYPE_OF[type(msg)], encoder(msg, epoch_ns)
        typed = ros2_message(msg, epoch_ns)
        if typed is None:
            return None
        return typed[0], self.generic.encode(*typed)

    def transforms(self, pairs: Sequence[tuple[str, str]], ns: int, translation: np.ndarray,
                   rotation: np.ndarray) -> bytes:
        """A TFMessage's CDR: ``pairs`` (parent, child) at ``translation`` (n × 3) and
        ``rotation`` (n × 4, w x y z), every header stamped ``ns``."""
        if not self.fast:
            return self.generic.encode(TF_TYPE, tf_message(pairs, ns, translation, rotation))
        key = tuple(pairs)
        encoder = self._tf.get(key)
        if encoder is None:
            if len(self._tf) >= _CACHE_LIMIT:
                self._tf.clear()
            encoder = self._tf[key] = TfEncoder(key)
        return encoder(ns, translation, rotation)

    def imu_transform(self, msg: Imu, epoch_ns: int, parent: str = "world") -> bytes:
        """The TFMessage of the IMU frame alone (its orientation, at the origin): what
        :func:`~bar.record.ros2_types.imu_transform` holds."""
        q = np.asarray(msg.orientation, dtype=float).reshape(1, -1)
        if q.shape != (1, 4):
            raise ValueError(f"an IMU orientation has 4 numbers, not {q.size}")
        return self.transforms(((parent, msg.header.frame_id or IMU_FRAME),),
                               stamp_ns(msg.header.stamp, epoch_ns), np.zeros((1, 3)), q)

