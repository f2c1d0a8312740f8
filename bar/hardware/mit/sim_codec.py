"""The simulated firmware's codec, one frame at a time: :mod:`codec`'s arithmetic as tables.

A simulated bus answers a handful of frames per batch, where numpy's cost per call (about
a microsecond here, some fifty calls a batch) was most of the firmware's work. The same
float32 arithmetic is computed once per motor range instead, with :mod:`codec`'s own
functions, so that the frames are the firmware's to the bit (a test checks every preset):

* **decoding a command field** is one lookup in the float32 value of each count, made by
  :func:`~bar.hardware.mit.codec.decode_commands` itself over every count;
* **encoding a reply field** is a binary search (:func:`bisect.bisect_right`) in the
  field's thresholds: for each count, the smallest float32 value that
  :func:`~bar.hardware.mit.codec.float_to_uint` takes to at least that count (found by
  bisecting the float32 values of the range, with ``float_to_uint`` as the test). The count
  of a value is the number of thresholds at or below it, once the value is clamped to the
  range and rounded to float32 as ``float_to_uint`` does first.

:class:`FieldTables` holds one motor's tables; motors of the same ranges share them.
"""

from __future__ import annotations

from array import array
from bisect import bisect_right
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bar.hardware.mit.codec import F32, Ranges, decode_commands, float_to_uint

_SIGN = np.uint64(0x80000000)
_LOW32 = np.uint64(0xFFFFFFFF)


def _keys(x: NDArray[np.float32]) -> NDArray[np.uint64]:
    """float32 → unsigned keys in the order of the values (negative floats flipped)."""
    u = x.view(np.uint32).astype(np.uint64)
    return np.where(u & _SIGN, ~u & _LOW32, u | _SIGN)


def _values(k: NDArray[np.uint64]) -> NDArray[np.float32]:
    """The inverse of :func:`_keys`."""
    u = np.where(k & _SIGN, k ^ _SIGN, ~k & _LOW32)
    return u.astype(np.uint32).view(np.float32)


def thresholds(lo: float, hi: float, bits: int) -> list[float]:
    """For counts 1 .. 2**bits - 1, the smallest float32 in [lo, hi] that
    :func:`float_to_uint` maps to at least that count (``inf`` for a count never reached).
    """
    lo32, hi32 = np.array([lo], dtype=F32), np.array([hi], dtype=F32)
    want = np.arange(1, 1 << bits, dtype=np.int64)
    k_lo, k_hi = int(_keys(lo32)[0]), int(_keys(hi32)[0])
    a = np.full(want.size, k_lo, dtype=np.uint64)       # the answer lies in [a, b]
    b = np.full(want.size, k_hi + 1, dtype=np.uint64)   # b = k_hi + 1: not reached
    while True:
        open_ = a < b
        if not open_.any():
            break
        mid = (a + b) // np.uint64(2)
        counts = float_to_uint(_values(mid), lo32, hi32, bits)
        reached = counts >= want
        b = np.where(open_ & reached, mid, b)
        a = np.where(open_ & ~reached, mid + np.uint64(1), a)
    out = _values(np.minimum(a, np.uint64(k_hi))).astype(np.float64)
    out[a > k_hi] = np.inf
    return out.tolist()


@dataclass(frozen=True, slots=True)
class FieldTables:
    """One motor range's tables: command decoding and reply encoding."""

    p: array[float]
    """The decoded position of each of the 65,536 counts (float32 values)."""
    v: array[float]
    kp: array[float]
    kd: array[float]
    t: array[float]
    p_limits: tuple[float, float]
    """The position range (float32 bounds as floats)."""
    v_limits: tuple[float, float]
    t_limits: tuple[float, float]
    p_thresholds: list[float]
    """Where each position count starts (see :func:`thresholds`)."""
    v_thresholds: list[float]
    t_thresholds: list[float]


_CACHE: dict[tuple[float, ...], FieldTables] = {}


def tables_for(r: Ranges, row: int) -> FieldTables:
    """The tables of motor ``row`` of ``r`` (made once per distinct range)."""
    key = tuple(float(getattr(r, f)[row]) for f in (
        "p_min", "p_max", "v_min", "v_max", "kp_min", "kp_max", "kd_min", "kd_max",
        "t_min", "t_max"))
    found = _CACHE.get(key)
    if found is None:
        found = _CACHE[key] = _build(r.take(np.array([row], dtype=np.intp)))
    return found


def _build(r: Ranges) -> FieldTables:
    n = 1 << 16
    c = np.arange(n, dtype=np.uint64)
    c12 = c & np.uint64(0xFFF)
    words = ((c << np.uint64(48)) | (c12 << np.uint64(36)) | (c12 << np.uint64(24))
             | (c12 << np.uint64(12)) | c12)
    frames = words.astype(">u8").view(np.uint8).reshape(n, 8)
    d = decode_commands(frames, r.take(np.zeros(n, dtype=np.intp)))

    def table(x: NDArray[np.float32], size: int) -> array[float]:
        return array("d", x[:size].astype(np.float64).tobytes())

    lim = [(float(lo[0]), float(hi[0])) for lo, hi in
           ((r.p_min, r.p_max), (r.v_min, r.v_max), (r.t_min, r.t_max))]
    return FieldTables(
        table(d.p, n), table(d.v, 4096), table(d.kp, 4096), table(d.kd, 4096),
        table(d.t, 4096), lim[0], lim[1], lim[2],
        thresholds(*lim[0], 16), thresholds(*lim[1], 12), thresholds(*lim[2], 12))


class ReplyCounts:
    """Reply fields → counts, as :func:`~bar.hardware.mit.codec.pack_replies` makes them."""

    __slots__ = ("_f32",)

    def __init__(self) -> None:
        self._f32 = array("f", [0.0])  # storing a float here rounds it to float32

    def count(self, x: float, limits: tuple[float, float], edges: list[float]) -> int:
        """``float_to_uint(x)`` for one value: clamp, round to float32, count the edges."""
        lo, hi = limits
        if not x >= lo:  # below, or NaN (fmax(NaN, lo) is lo)
            x = lo
        elif x > hi:
            x = hi
        f = self._f32
        f[0] = x
        return bisect_right(edges, f[0])

    def word(self, tables: FieldTables, p: float, v: float, t: float) -> int:
        """Bits 16..55 of the reply's big-endian word: position, velocity, torque counts."""
        f = self._f32  # written out three times: this runs for every reply
        lo, hi = tables.p_limits
        f[0] = lo if not p >= lo else (hi if p > hi else p)
        out = bisect_right(tables.p_thresholds, f[0]) << 40
        lo, hi = tables.v_limits
        f[0] = lo if not v >= lo else (hi if v > hi else v)
        out |= bisect_right(tables.v_thresholds, f[0]) << 28
        lo, hi = tables.t_limits
        f[0] = lo if not t >= lo else (hi if t > hi else t)
        return out | bisect_right(tables.t_thresholds, f[0]) << 16
