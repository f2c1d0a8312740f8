"""The MIT-mode CAN codec: command frames, the three reply forms, special frames.

**Command** (8 bytes, big-endian bit fields, the same for every MIT-mode firmware)::

    byte  0        1        2        3        4        5        6        7
          pppppppp pppppppp vvvvvvvv vvvvKKKK KKKKKKKK DDDDDDDD DDDDtttt tttttttt
          position 16 bits, velocity 12, kp 12, kd 12, feed-forward torque 12

Each value is clamped to its range (``fminf(fmaxf(min, x), max)``, so NaN becomes ``min``),
then converted as the reference firmware's ``float_to_uint`` does it, in float32::

    (int)((x - min) * (float)((1 << bits) - 1) / (max - min))     truncating

numpy float32 arithmetic rounds each operation as an IEEE-754 single, as a Cortex-M FPU
does, so the counts are the firmware's to the bit. Every motor of a tick is encoded with
one set of array operations (:func:`encode_commands`).

**Replies**:

* ``mit6`` — 6 bytes (Mini Cheetah firmware, early CubeMars): ``id``, position 16,
  velocity 12, torque 12.
* ``damiao`` — 8 bytes: byte 0 is ``state << 4 | (id & 0xF)``; bytes 1–5 as ``mit6``;
  byte 6 the MOS temperature and byte 7 the rotor temperature (°C). States: 0 disabled,
  1 enabled, 8 overvoltage, 9 undervoltage, A overcurrent, B MOS over-temperature, C rotor
  over-temperature, D communication lost, E overload.
* ``cubemars`` — 8 bytes: bytes 0–5 as ``mit6``; byte 6 the motor temperature (°C), byte 7
  an error code (0 none, 1 over-temperature, 2 over-current, 3 over-voltage,
  4 under-voltage, 5 encoder, 6 phase-current unbalance, 7 motor lock-up).

Decoding is ``uint_to_float``: ``(float)x * (max - min) / (float)((1 << bits) - 1) + min``.

**Special frames**: seven ``0xFF`` then ``0xFC`` (enter motor mode), ``0xFD`` (exit motor
mode), ``0xFE`` (set the current position as zero), ``0xFB`` (Damiao: clear error). A
legitimate command encodes to exactly one of them when position, velocity, kp and kd are
all at the top of their ranges and the torque is within four counts of it. The firmware
cannot tell the difference, so such a command would re-zero the encoder or drop the motor
out of motor mode. :func:`encode_commands` never produces one: it moves the *position*
field down by one count (its finest field: 16 bits, 0.38 mrad on ±12.5 rad, towards the
inside of the range) and counts the event.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum, StrEnum

import numpy as np
from numpy.typing import NDArray

F32 = np.float32
U8 = NDArray[np.uint8]
F32A = NDArray[np.float32]

FRAME_BYTES = 8
MAX16 = F32((1 << 16) - 1)
MAX12 = F32((1 << 12) - 1)


class Special(IntEnum):
    """The last byte of a special frame (the first seven are 0xFF)."""

    ENTER_MOTOR_MODE = 0xFC
    EXIT_MOTOR_MODE = 0xFD
    SET_ZERO = 0xFE
    CLEAR_ERROR = 0xFB


SPECIAL_BYTES = frozenset(int(s) for s in Special)


def special_frame(kind: Special) -> bytes:
    """The 8 bytes of a special frame."""
    return b"\xff" * 7 + bytes([int(kind)])


def special_kind(data: bytes | bytearray) -> Special | None:
    """Which special frame ``data`` is, or None for anything else."""
    if len(data) == FRAME_BYTES and data[7] in SPECIAL_BYTES and data[:7] == b"\xff" * 7:
        return Special(data[7])
    return None


class ReplyFormat(StrEnum):
    """How a motor answers (see the module docstring)."""

    MIT6 = "mit6"
    DAMIAO = "damiao"
    CUBEMARS = "cubemars"


DAMIAO_STATES: dict[int, str] = {
    0x0: "disabled",
    0x1: "enabled",
    0x8: "overvoltage",
    0x9: "undervoltage",
    0xA: "overcurrent",
    0xB: "MOS over-temperature",
    0xC: "rotor over-temperature",
    0xD: "communication lost",
    0xE: "overload",
}
DAMIAO_ENABLED = 0x1
DAMIAO_DISABLED = 0x0

CUBEMARS_ERRORS: dict[int, str] = {
    0: "no error",
    1: "over-temperature",
    2: "over-current",
    3: "over-voltage",
    4: "under-voltage",
    5: "encoder fault",
    6: "phase-current unbalance",
    7: "motor lock-up",
}


def damiao_state_name(code: int) -> str:
    """A Damiao state code in words."""
    return DAMIAO_STATES.get(code, f"unknown state 0x{code:X}")


def cubemars_error_name(code: int) -> str:
    """A CubeMars error code in words."""
    return CUBEMARS_ERRORS.get(code, f"unknown error {code}")


@dataclass(frozen=True, slots=True)
class Ranges:
    """Per-motor ranges of the five fields, float32 arrays of one value per motor."""

    p_min: F32A
    p_max: F32A
    v_min: F32A
    v_max: F32A
    kp_min: F32A
    kp_max: F32A
    kd_min: F32A
    kd_max: F32A
    t_min: F32A
    t_max: F32A
    lo5: F32A = field(init=False, repr=False, compare=False)
    """The five minima stacked (5 × motors), for encoding all fields in one go."""
    hi5: F32A = field(init=False, repr=False, compare=False)
    span5: F32A = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        lo = np.stack((self.p_min, self.v_min, self.kp_min, self.kd_min, self.t_min))
        hi = np.stack((self.p_max, self.v_max, self.kp_max, self.kd_max, self.t_max))
        object.__setattr__(self, "lo5", lo.astype(F32))
        object.__setattr__(self, "hi5", hi.astype(F32))
        object.__setattr__(self, "span5", (self.hi5 - self.lo5).astype(F32))

    @classmethod
    def symmetric(
        cls,
        p_max: NDArray[np.floating] | list[float] | float,
        v_max: NDArray[np.floating] | list[float] | float,
        kp_max: NDArray[np.floating] | list[float] | float,
        kd_max: NDArray[np.floating] | list[float] | float,
        t_max: NDArray[np.floating] | list[float] | float,
        n: int | None = None,
    ) -> Ranges:
        """P, V and T in ±max; KP and KD in [0, max] (the usual firmware ranges)."""
        arrays = [np.atleast_1d(np.asarray(a, dtype=F32)) for a in (p_max, v_max, kp_max,
                                                                       kd_max, t_max)]
        size = n if n is not None else max(len(a) for a in arrays)
        p, v, kp, kd, t = (np.broadcast_to(a, (size,)).copy() for a in arrays)
        zero = np.zeros(size, dtype=F32)
        return cls(-p, p, -v, v, zero, kp, zero.copy(), kd, -t, t)

    def __len__(self) -> int:
        return len(self.p_min)

    def take(self, index: NDArray[np.intp]) -> Ranges:
        """The ranges of the motors at ``index``."""
        return Ranges(*(getattr(self, f)[index] for f in _RANGE_FIELDS))

    def count(self, field: str) -> NDArray[np.float64]:
        """The size of one count of ``field`` ('p', 'v', 'kp', 'kd', 't'), per motor."""
        lo = getattr(self, f"{field}_min").astype(np.float64)
        hi = getattr(self, f"{field}_max").astype(np.float64)
        return (hi - lo) / float(MAX16 if field == "p" else MAX12)


_RANGE_FIELDS = ("p_min", "p_max", "v_min", "v_max", "kp_min", "kp_max", "kd_min", "kd_max",
                 "t_min", "t_max")
_SCALE5 = np.array([[MAX16], [MAX12], [MAX12], [MAX12], [MAX12]], dtype=F32)
_SCALE3 = np.array([[MAX16], [MAX12], [MAX12]], dtype=F32)
_PVT = np.array([0, 1, 4])
_U8, _U12, _U16, _U24, _U28, _U36, _U40, _U48, _U56 = (
    np.uint64(b) for b in (8, 12, 16, 24, 28, 36, 40, 48, 56))
_M8, _M12, _M16 = np.uint64(0xFF), np.uint64(0xFFF), np.uint64(0xFFFF)
_M16_12 = np.array([[0xFFFF], [0xFFF], [0xFFF]], dtype=np.uint64)


def float_to_uint(x: NDArray[np.floating], lo: F32A, hi: F32A, bits: int) -> NDArray[np.int64]:
    """Clamp and convert as the firmware does, element-wise (float32 arithmetic)."""
    scale = MAX16 if bits == 16 else F32((1 << bits) - 1)
    x32 = np.fmin(np.fmax(np.asarray(x, dtype=F32), lo), hi)
    y = ((x32 - lo) * scale) / (hi - lo)
    return y.astype(np.int64)


def uint_to_float(x: NDArray[np.integer], lo: F32A, hi: F32A, bits: int) -> F32A:
    """The firmware's ``uint_to_float``, element-wise (float32 arithmetic)."""
    scale = MAX16 if bits == 16 else F32((1 << bits) - 1)
    y = (x.astype(F32) * (hi - lo)) / scale + lo
    return y.astype(F32, copy=False)


@dataclass(frozen=True, slots=True)
class Counts:
    """The integer fields of command frames, one value per motor."""

    p: NDArray[np.int64]
    v: NDArray[np.int64]
    kp: NDArray[np.int64]
    kd: NDArray[np.int64]
    t: NDArray[np.int64]


def command_counts(
    p: NDArray[np.floating],
    v: NDArray[np.floating],
    kp: NDArray[np.floating],
    kd: NDArray[np.floating],
    t: NDArray[np.floating],
    r: Ranges,
) -> Counts:
    """The raw counts of each field, before the special-frame rule.

    All five fields in one set of float32 operations, element by element the same as
    :func:`float_to_uint` on each.
    """
    x = np.stack((p, v, kp, kd, t)).astype(F32)
    lo, hi = r.lo5, r.hi5
    np.fmax(x, lo, out=x)
    np.fmin(x, hi, out=x)
    x -= lo
    x *= _SCALE5
    x /= r.span5
    c = x.astype(np.int64)
    return Counts(c[0], c[1], c[2], c[3], c[4])


def avoid_special(c: Counts) -> int:
    """Move the position of every command that would be a special frame down one count.

    Returns how many were moved. A special frame is all ones in position, velocity, kp and
    kd, and a torque of 0xFFB..0xFFE (the frame then ends FF FB..FE).
    """
    hit = (c.p == 0xFFFF) & (c.v == 0xFFF) & (c.kp == 0xFFF) & (c.kd == 0xFFF)
    if not hit.any():
        return 0
    hit &= (c.t >= 0xFFB) & (c.t <= 0xFFE)
    n = int(hit.sum())
    if n:
        c.p[hit] -= 1
    return n


def pack_commands(c: Counts, out: U8) -> U8:
    """Pack counts into ``out`` (motors × 8 bytes, C-contiguous): one big-endian word each."""
    word = c.p.astype(np.uint64) << _U48
    word |= c.v.astype(np.uint64) << _U36
    word |= c.kp.astype(np.uint64) << _U24
    word |= c.kd.astype(np.uint64) << _U12
    word |= c.t.astype(np.uint64)
    out.view(">u8")[:, 0] = word
    return out


def encode_commands(
    p: NDArray[np.floating],
    v: NDArray[np.floating],
    kp: NDArray[np.floating],
    kd: NDArray[np.floating],
    t: NDArray[np.floating],
    r: Ranges,
    out: U8 | None = None,
) -> tuple[U8, int]:
    """Encode one command per motor; returns (motors × 8 bytes, special frames avoided)."""
    c = command_counts(p, v, kp, kd, t, r)
    moved = avoid_special(c)
    if out is None:
        out = np.empty((len(c.p), FRAME_BYTES), dtype=np.uint8)
    return pack_commands(c, out), moved


def _words(frames: U8) -> NDArray[np.uint64]:
    """Each 8-byte row as one big-endian unsigned word."""
    return np.ascontiguousarray(frames, dtype=np.uint8).view(">u8")[:, 0].astype(np.uint64)


def unpack_command_counts(frames: U8) -> Counts:
    """The fields of command frames (motors × 8 bytes) as counts."""
    w = _words(frames)
    return Counts(
        (w >> _U48).astype(np.int64),
        ((w >> _U36) & _M12).astype(np.int64),
        ((w >> _U24) & _M12).astype(np.int64),
        ((w >> _U12) & _M12).astype(np.int64),
        (w & _M12).astype(np.int64),
    )


@dataclass(frozen=True, slots=True)
class Commands:
    """Decoded command frames (what the firmware will apply), float32 per motor."""

    p: F32A
    v: F32A
    kp: F32A
    kd: F32A
    t: F32A


def decode_commands(frames: U8, r: Ranges) -> Commands:
    """What a motor reads from command frames (the firmware's ``unpack_cmd``)."""
    c = unpack_command_counts(frames)
    x = np.stack((c.p, c.v, c.kp, c.kd, c.t)).astype(F32)
    x *= r.span5
    x /= _SCALE5
    x += r.lo5
    return Commands(x[0], x[1], x[2], x[3], x[4])


@dataclass(frozen=True, slots=True)
class Replies:
    """Decoded replies, one entry per frame.

    ``id_byte`` is byte 0 as sent (for Damiao it holds the state in its high nibble).
    ``status`` is the Damiao state or the CubeMars error code, -1 where the form has none;
    ``temperature`` is the rotor/motor temperature and ``mos_temperature`` the Damiao MOS
    temperature (°C), NaN where the form has none.
    """

    id_byte: NDArray[np.int64]
    p: F32A
    v: F32A
    t: F32A
    status: NDArray[np.int64]
    temperature: NDArray[np.float64]
    mos_temperature: NDArray[np.float64]


def reply_counts(frames: U8) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
    """Position, velocity and torque counts of reply frames (rows of 8 bytes, a 6-byte
    reply padded)."""
    w = _words(frames)
    return (
        ((w >> _U40) & _M16).astype(np.int64),
        ((w >> _U28) & _M12).astype(np.int64),
        ((w >> _U16) & _M12).astype(np.int64),
    )


def decode_replies(
    frames: U8,
    lengths: NDArray[np.integer],
    formats: NDArray[np.int8],
    r: Ranges,
) -> Replies:
    """Decode reply rows (k × 8 bytes, ``lengths`` 6 or 8, ``formats`` :data:`FORMAT_CODES`)."""
    w = _words(frames)
    x = np.stack((w >> _U40, w >> _U28, w >> _U16))
    x &= _M16_12
    x = x.astype(F32)
    n = len(w)
    long = lengths >= FRAME_BYTES
    dm = long & (formats == FORMAT_CODES[ReplyFormat.DAMIAO])
    cm = long & (formats == FORMAT_CODES[ReplyFormat.CUBEMARS])
    id_byte = (w >> _U56).astype(np.int64)
    b6 = ((w >> _U8) & _M8).astype(np.int64)
    b7 = (w & _M8).astype(np.int64)
    if dm.any() or cm.any():
        status = np.where(dm, id_byte >> 4, np.where(cm, b7, -1))
        temperature = np.where(dm, b7, np.where(cm, (b6 ^ 0x80) - 0x80, np.nan))  # CubeMars: signed
        mos = np.where(dm, b6, np.nan)
    else:
        status = np.full(n, -1, dtype=np.int64)
        temperature = np.full(n, np.nan)
        mos = temperature.copy()
    x *= r.span5[_PVT]
    x /= _SCALE3
    x += r.lo5[_PVT]
    return Replies(id_byte, x[0], x[1], x[2], status, temperature.astype(np.float64),
                   mos.astype(np.float64))


FORMAT_CODES: dict[ReplyFormat, int] = {
    ReplyFormat.MIT6: 0,
    ReplyFormat.DAMIAO: 1,
    ReplyFormat.CUBEMARS: 2,
}


def reply_header(
    fmt: ReplyFormat | NDArray[np.int8],
    id_byte: NDArray[np.integer],
    status: NDArray[np.integer] | None = None,
    temperature: NDArray[np.floating] | None = None,
    mos_temperature: NDArray[np.floating] | None = None,
) -> NDArray[np.uint8]:
    """Bytes 0, 6 and 7 of reply frames (k × 3): id (and Damiao state), temperatures, error.

    For ``damiao`` rows ``id_byte`` is the motor id and ``status`` its state (high nibble
    of byte 0); for ``cubemars`` rows ``status`` is the error code (byte 7); ``mit6`` rows
    have only byte 0.
    """
    ids = np.asarray(id_byte, dtype=np.int64)
    n = len(ids)
    codes = (np.full(n, FORMAT_CODES[fmt], dtype=np.int8) if isinstance(fmt, ReplyFormat)
             else np.asarray(fmt))
    st = np.zeros(n, dtype=np.int64) if status is None else np.asarray(status, dtype=np.int64)
    temp = np.zeros(n) if temperature is None else np.asarray(temperature, dtype=np.float64)
    mos = temp if mos_temperature is None else np.asarray(mos_temperature, dtype=np.float64)
    dm = codes == FORMAT_CODES[ReplyFormat.DAMIAO]
    cm = codes == FORMAT_CODES[ReplyFormat.CUBEMARS]
    t_byte = np.clip(np.round(temp), -128, 255).astype(np.int64)
    out = np.zeros((n, 3), dtype=np.uint8)
    out[:, 0] = np.where(dm, ((st & 0xF) << 4) | (ids & 0xF), ids & 0xFF)
    out[:, 1] = np.where(dm, np.clip(np.round(mos), 0, 255).astype(np.int64),
                         np.where(cm, t_byte & 0xFF, 0))
    out[:, 2] = np.where(dm, np.clip(t_byte, 0, 255), np.where(cm, st & 0xFF, 0))
    return out


def pack_replies(
    p: NDArray[np.floating],
    v: NDArray[np.floating],
    t: NDArray[np.floating],
    r: Ranges,
    header: NDArray[np.uint8],
    out: U8,
) -> U8:
    """Reply frames into ``out`` (k × 8) from the state and :func:`reply_header` bytes."""
    p_c = float_to_uint(p, r.p_min, r.p_max, 16)
    v_c = float_to_uint(v, r.v_min, r.v_max, 12)
    t_c = float_to_uint(t, r.t_min, r.t_max, 12)
    out[:, 0] = header[:, 0]
    out[:, 1] = p_c >> 8
    out[:, 2] = p_c & 0xFF
    out[:, 3] = v_c >> 4
    out[:, 4] = ((v_c & 0xF) << 4) | (t_c >> 8)
    out[:, 5] = t_c & 0xFF
    out[:, 6] = header[:, 1]
    out[:, 7] = header[:, 2]
    return out


def encode_replies(
    id_byte: NDArray[np.integer],
    p: NDArray[np.floating],
    v: NDArray[np.floating],
    t: NDArray[np.floating],
    r: Ranges,
    fmt: ReplyFormat | NDArray[np.int8],
    status: NDArray[np.integer] | None = None,
    temperature: NDArray[np.floating] | None = None,
    mos_temperature: NDArray[np.floating] | None = None,
) -> U8:
    """Reply frames as the firmware sends them (see :func:`reply_header` for the fields).

    ``fmt`` is one :class:`ReplyFormat` for all rows (the result is then k × 6 for
    ``mit6``, else k × 8) or an array of :data:`FORMAT_CODES` per row (always k × 8; a
    ``mit6`` row's last two bytes are zero and not sent).
    """
    header = reply_header(fmt, id_byte, status, temperature, mos_temperature)
    out = pack_replies(p, v, t, r, header, np.zeros((len(header), FRAME_BYTES), np.uint8))
    if fmt is ReplyFormat.MIT6:
        return out[:, :6].copy()
    return out


class ReplyDecoder:
    """Decodes the replies of a fixed set of motors into preallocated arrays.

    The same arithmetic as :func:`decode_replies` (a test checks they agree), for the
    common tick where every motor answered: the formats' masks, ranges and output arrays
    are made once, so a tick's decode is a few in-place numpy operations and no
    allocation beyond numpy's temporaries.
    """

    def __init__(self, formats: NDArray[np.int8], r: Ranges) -> None:
        n = len(formats)
        self.n = n
        self._dm = formats == FORMAT_CODES[ReplyFormat.DAMIAO]
        self._cm = formats == FORMAT_CODES[ReplyFormat.CUBEMARS]
        self._any_status = bool(self._dm.any() or self._cm.any())
        self._span = r.span5[_PVT].copy()
        self._lo = r.lo5[_PVT].copy()
        self._x = np.zeros((3, n), dtype=np.uint64)
        self._f = np.zeros((3, n), dtype=F32)
        self._w = np.zeros(n, dtype=np.uint64)
        self._b = np.zeros(n, dtype=np.uint64)
        self.id_byte = np.zeros(n, dtype=np.int64)
        self.status = np.full(n, -1, dtype=np.int64)
        self.temperature = np.full(n, np.nan)
        self.mos_temperature = np.full(n, np.nan)
        self._long = np.zeros(n, dtype=bool)
        self._mask = np.zeros(n, dtype=bool)

    def decode(self, frames: U8, lengths: NDArray[np.integer]) -> Replies:
        """Decode ``frames`` (n × 8, C-contiguous) with their ``lengths``; views, reused."""
        w = self._w
        np.copyto(w, frames.view(">u8")[:, 0], casting="unsafe")
        x = self._x
        np.right_shift(w, _U40, out=x[0])
        np.right_shift(w, _U28, out=x[1])
        np.right_shift(w, _U16, out=x[2])
        x &= _M16_12
        f = self._f
        np.copyto(f, x, casting="unsafe")
        f *= self._span
        f /= _SCALE3
        f += self._lo
        np.right_shift(w, _U56, out=self._b)
        np.copyto(self.id_byte, self._b, casting="unsafe")
        if self._any_status:
            self._status(w, lengths)
        return Replies(self.id_byte, f[0], f[1], f[2], self.status, self.temperature,
                       self.mos_temperature)

    def _status(self, w: NDArray[np.uint64], lengths: NDArray[np.integer]) -> None:
        long = np.greater_equal(lengths, FRAME_BYTES, out=self._long)
        b6 = ((w >> _U8) & _M8).astype(np.int64)
        b7 = (w & _M8).astype(np.int64)
        self.status.fill(-1)
        self.temperature.fill(np.nan)
        self.mos_temperature.fill(np.nan)
        dm = np.logical_and(long, self._dm, out=self._mask)
        self.status[dm] = self.id_byte[dm] >> 4
        self.temperature[dm] = b7[dm]
        self.mos_temperature[dm] = b6[dm]
        cm = np.logical_and(long, self._cm, out=self._mask)
        self.status[cm] = b7[cm]
        self.temperature[cm] = (b6[cm] ^ 0x80) - 0x80  # CubeMars: signed
