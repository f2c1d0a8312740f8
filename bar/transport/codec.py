"""bar's messages on the wire: a compact, self-checking binary encoding.

Every payload is ``b"BAR"``, a format version byte (1), a type byte, then the fields of
that type in declaration order, little-endian:

==========  ===================================================================
kind        bytes
==========  ===================================================================
f64         8-byte IEEE double
i32         4-byte signed integer
bool        1 byte, 0 or 1
str         u32 length, then UTF-8
strs        u32 count, u32 byte length, then the UTF-8 names joined by NUL
array       u32 count, then count f64 (numpy ``<f8``; decoded as a new float64 array)
ints        u32 count, then count i32
header      f64 stamp, str frame_id
faults      u32 count, then (str kind, str joint, f64 value, f64 limit) each
==========  ===================================================================

========  ==============  ==========================================================
type id   message         fields
========  ==============  ==========================================================
1         JointState      header, strs name, array position, velocity, effort
2         Imu             header, array orientation, angular_velocity,
                          linear_acceleration
3         Joy             header, array axes, ints buttons
4         MITCommand      header, strs joint_names, array position, velocity, effort,
                          stiffness, damping
5         StandbyState    header, bool is_finished, i32 segment, f64 progress
6         SafetyStatus    header, bool ok, faults, str message
7         ControlMode     header, str state, str active_controller, f64 time_in_state,
                          str last_refused_intent, str last_refusal_reason
100       TriggerResult   bool success, str message (a service reply)
========  ==============  ==========================================================

Decoding checks the magic, version, type, every length against the bytes left (before
anything is allocated: a count claiming 2^31 elements in a short payload is refused at
once), and that nothing trails; any mismatch raises :class:`CodecError`, the only error
:func:`decode` raises. :func:`message_type` reads the type byte alone, so a receiver can
refuse a wrong type or an oversized payload without decoding it
(:data:`MAX_PAYLOAD_BYTES`). Values are not range-checked here: the receiver does that
(RemotePolicyController rejects a command with NaN). Joint name lists are cached both
ways, since they repeat in every message.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from bar.errors import BarError
from bar.msgs import (
    ControlMode,
    Fault,
    FaultKind,
    Header,
    Imu,
    JointState,
    Joy,
    MITCommand,
    SafetyStatus,
    StandbyState,
    Twist,
)

MAGIC = b"BAR"
VERSION = 1
_F64 = struct.Struct("<d")
_I32 = struct.Struct("<i")
_U32 = struct.Struct("<I")
_NAMES_CACHE_SIZE = 16


class CodecError(BarError):
    """A payload that is not a bar message of a known type."""


@dataclass(frozen=True, slots=True)
class Reply:
    """A decoded service reply (the fields of a trigger service's answer)."""

    success: bool
    message: str


class _Writer:
    __slots__ = ("parts",)

    def __init__(self, type_id: int) -> None:
        self.parts: list[bytes] = [MAGIC + bytes((VERSION, type_id))]

    def f64(self, v: float) -> None:
        self.parts.append(_F64.pack(float(v)))

    def i32(self, v: int) -> None:
        self.parts.append(_I32.pack(int(v)))

    def flag(self, v: bool) -> None:
        self.parts.append(b"\x01" if v else b"\x00")

    def text(self, s: str) -> None:
        b = s.encode()
        self.parts.append(_U32.pack(len(b)) + b)

    def names(self, names: list[str]) -> None:
        key = tuple(names)
        cached = _encoded_names.get(key)
        if cached is None:
            if any("\x00" in s for s in names):
                raise CodecError("a name holds a NUL character")
            joined = "\x00".join(names).encode()
            cached = _U32.pack(len(names)) + _U32.pack(len(joined)) + joined
            if len(_encoded_names) >= _NAMES_CACHE_SIZE:
                _encoded_names.clear()
            _encoded_names[key] = cached
        self.parts.append(cached)

    def array(self, values: Any) -> None:
        a = np.asarray(values, dtype="<f8")
        if a.ndim != 1:
            a = a.reshape(-1)
        self.parts.append(_U32.pack(a.size) + a.tobytes())

    def ints(self, values: Any) -> None:
        vs = [int(v) for v in values]
        self.parts.append(_U32.pack(len(vs)) + struct.pack(f"<{len(vs)}i", *vs))

    def header(self, h: Header) -> None:
        self.f64(h.stamp)
        self.text(h.frame_id)

    def done(self) -> bytes:
        return b"".join(self.parts)


_encoded_names: dict[tuple[str, ...], bytes] = {}
_decoded_names: dict[bytes, list[str]] = {}


class _Reader:
    __slots__ = ("data", "pos")

    def __init__(self, data: bytes) -> None:
        self.data = data
        self.pos = 5

    def _take(self, n: int) -> int:
        start = self.pos
        end = start + n
        if n < 0 or end > len(self.data):
            raise CodecError(f"payload truncated: {n} bytes wanted at offset {start}, "
                             f"{len(self.data) - start} left")
        self.pos = end
        return start

    def f64(self) -> float:
        return float(_F64.unpack_from(self.data, self._take(8))[0])

    def i32(self) -> int:
        return int(_I32.unpack_from(self.data, self._take(4))[0])

    def count(self) -> int:
        return int(_U32.unpack_from(self.data, self._take(4))[0])

    def flag(self) -> bool:
        b = self.data[self._take(1)]
        if b not in (0, 1):
            raise CodecError(f"boolean byte is {b}, not 0 or 1")
        return bool(b)

    def text(self) -> str:
        n = self.count()
        start = self._take(n)
        try:
            return self.data[start:start + n].decode()
        except UnicodeDecodeError as exc:
            raise CodecError(f"string is not UTF-8: {exc}") from None

    def names(self) -> list[str]:
        n = self.count()
        size = self.count()
        start = self._take(size)
        raw = self.data[start:start + size]
        cached = _decoded_names.get(raw)
        if cached is None or len(cached) != n:
            try:
                cached = raw.decode().split("\x00") if n else []
            except UnicodeDecodeError as exc:
                raise CodecError(f"names are not UTF-8: {exc}") from None
            if len(cached) != n:
                raise CodecError(f"{len(cached)} names where {n} were announced")
            if len(_decoded_names) >= _NAMES_CACHE_SIZE:
                _decoded_names.clear()
            _decoded_names[raw] = cached
        return list(cached)

    def array(self) -> np.ndarray:
        n = self.count()
        start = self._take(8 * n)
        return np.frombuffer(self.data, dtype="<f8", count=n, offset=start).astype(np.float64)

    def ints(self) -> list[int]:
        n = self.count()
        start = self._take(4 * n)
        return list(struct.unpack_from(f"<{n}i", self.data, start))

    def header(self) -> Header:
        return Header(self.f64(), self.text())


# ------------------------------------------------------------------ per type
def _w_joint_state(m: JointState, w: _Writer) -> None:
    w.header(m.header)
    w.names(m.name)
    w.array(m.position)
    w.array(m.velocity)
    w.array(m.effort)


def _r_joint_state(r: _Reader) -> JointState:
    return JointState(r.header(), r.names(), r.array(), r.array(), r.array())


def _w_imu(m: Imu, w: _Writer) -> None:
    w.header(m.header)
    w.array(m.orientation)
    w.array(m.angular_velocity)
    w.array(m.linear_acceleration)


def _r_imu(r: _Reader) -> Imu:
    return Imu(r.header(), r.array(), r.array(), r.array())


def _w_joy(m: Joy, w: _Writer) -> None:
    w.header(m.header)
    w.array(m.axes)
    w.ints(m.buttons)


def _r_joy(r: _Reader) -> Joy:
    return Joy(r.header(), [float(a) for a in r.array()], r.ints())


def _w_command(m: MITCommand, w: _Writer) -> None:
    w.header(m.header)
    w.names(m.joint_names)
    for a in (m.position, m.velocity, m.effort, m.stiffness, m.damping):
        w.array(a)


def _r_command(r: _Reader) -> MITCommand:
    return MITCommand(r.header(), r.names(), r.array(), r.array(), r.array(), r.array(),
                      r.array())


def _w_standby(m: StandbyState, w: _Writer) -> None:
    w.header(m.header)
    w.flag(m.is_finished)
    w.i32(m.segment)
    w.f64(m.progress)


def _r_standby(r: _Reader) -> StandbyState:
    return StandbyState(r.header(), r.flag(), r.i32(), r.f64())


def _w_safety(m: SafetyStatus, w: _Writer) -> None:
    w.header(m.header)
    w.flag(m.ok)
    w.parts.append(_U32.pack(len(m.faults)))
    for f in m.faults:
        w.text(str(f.kind))
        w.text(f.joint)
        w.f64(f.value)
        w.f64(f.limit)
    w.text(m.message)


def _r_safety(r: _Reader) -> SafetyStatus:
    header, ok = r.header(), r.flag()
    faults = []
    for _ in range(r.count()):
        kind = r.text()
        try:
            fault_kind = FaultKind(kind)
        except ValueError:
            raise CodecError(f"unknown fault kind {kind!r}") from None
        faults.append(Fault(fault_kind, r.text(), r.f64(), r.f64()))
    return SafetyStatus(header, ok, faults, r.text())


def _w_mode(m: ControlMode, w: _Writer) -> None:
    w.header(m.header)
    w.text(m.state)
    w.text(m.active_controller)
    w.f64(m.time_in_state)
    w.text(m.last_refused_intent)
    w.text(m.last_refusal_reason)


def _r_mode(r: _Reader) -> ControlMode:
    return ControlMode(r.header(), r.text(), r.text(), r.f64(), r.text(), r.text())


def _w_reply(m: Any, w: _Writer) -> None:
    w.flag(bool(m.success))
    w.text(str(m.message))


def _r_reply(r: _Reader) -> Reply:
    return Reply(r.flag(), r.text())


def _w_twist(m: Twist, w: _Writer) -> None:
    w.header(m.header)
    w.array(m.linear)
    w.array(m.angular)


def _r_twist(r: _Reader) -> Twist:
    return Twist(r.header(), r.array(), r.array())


_TYPES: list[tuple[int, type, Callable[[Any, _Writer], None], Callable[[_Reader], Any]]] = [
    (1, JointState, _w_joint_state, _r_joint_state),
    (2, Imu, _w_imu, _r_imu),
    (3, Joy, _w_joy, _r_joy),
    (4, MITCommand, _w_command, _r_command),
    (5, StandbyState, _w_standby, _r_standby),
    (6, SafetyStatus, _w_safety, _r_safety),
    (7, ControlMode, _w_mode, _r_mode),
    (8, Twist, _w_twist, _r_twist),
]
REPLY_TYPE = 100
_BY_CLASS = {cls: (tid, w) for tid, cls, w, _ in _TYPES}
_BY_ID: dict[int, Callable[[_Reader], Any]] = {tid: r for tid, _, _, r in _TYPES}
_BY_ID[REPLY_TYPE] = _r_reply


def encode(message: Any) -> bytes:
    """The wire bytes of a bar message (raise :class:`CodecError` for other types)."""
    entry = _BY_CLASS.get(type(message))
    if entry is None:
        raise CodecError(f"{type(message).__name__} has no wire encoding; known: "
                         f"{', '.join(c.__name__ for c in _BY_CLASS)}")
    type_id, write = entry
    w = _Writer(type_id)
    write(message, w)
    return w.done()


def encode_reply(success: bool, message: str) -> bytes:
    """A service reply: ``success`` and ``message`` (a trigger service's answer)."""
    w = _Writer(REPLY_TYPE)
    _w_reply(Reply(success, message), w)
    return w.done()


MAX_PAYLOAD_BYTES: dict[str, int] = {
    "JointState": 1 << 16,
    "Imu": 1024,
    "Joy": 4096,
    "MITCommand": 1 << 16,
    "StandbyState": 1024,
    "SafetyStatus": 1 << 16,
    "ControlMode": 4096,
    "Twist": 1024,
}
"""Largest payload a bridge accepts per message type, by default (bytes).

Sized for a robot of a few hundred joints: a 23-joint JointState is about 1.1 kB, a pad's
Joy (8 axes, 11 buttons) about 140 B. A Joy of 2 million buttons (8 MB) would take the
receiving thread tens of milliseconds to decode, holding the interpreter lock the control
loop needs; it is refused on its length alone."""
_NAME_BY_ID = {tid: cls.__name__ for tid, cls, _, _ in _TYPES}
MESSAGE_TYPES: dict[str, type] = {cls.__name__: cls for _, cls, _, _ in _TYPES}
"""The message classes with a wire encoding, by name."""


def message_type(data: bytes) -> str:
    """The name of the message type in ``data``'s header, without decoding the rest.

    Raises :class:`CodecError` when ``data`` is not a bar message of a known type.
    """
    if len(data) < 5 or data[:3] != MAGIC:
        raise CodecError("not a bar message (bad magic)")
    if data[3] != VERSION:
        raise CodecError(f"wire format version {data[3]}; this bar reads {VERSION}")
    name = _NAME_BY_ID.get(data[4])
    if name is None:
        raise CodecError(f"unknown message type {data[4]}")
    return name


def decode(data: bytes) -> Any:
    """The message in ``data``; :class:`CodecError` if it is not exactly one bar message."""
    if len(data) < 5 or data[:3] != MAGIC:
        raise CodecError("not a bar message (bad magic)")
    if data[3] != VERSION:
        raise CodecError(f"wire format version {data[3]}; this bar reads {VERSION}")
    read = _BY_ID.get(data[4])
    if read is None:
        raise CodecError(f"unknown message type {data[4]}")
    r = _Reader(data)
    try:
        message = read(r)
    except struct.error as exc:
        raise CodecError(f"payload truncated: {exc}") from None
    if r.pos != len(data):
        raise CodecError(f"{len(data) - r.pos} bytes trail the message")
    return message
