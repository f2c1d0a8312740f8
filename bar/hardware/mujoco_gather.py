"""Read many MuJoCo state values into one preallocated vector with one ``take``.

A control tick reads joint positions, velocities, actuator forces and the IMU's sensors:
six fancy-indexed copies from six MjData arrays, each a numpy call plus an MjData attribute
lookup (which builds a new array object every time). MuJoCo allocates every one of these
arrays inside one block, ``mjData.buffer`` (its ``mjDATA_POINTERS``, ``qpos`` first), so
a float64 view of that block lets one ``ndarray.take`` with precomputed flat indices fill
them all. :func:`gatherer` checks that every field really lies inside the block and is
aligned; if a MuJoCo version ever lays them out otherwise it falls back to one ``take``
per field (same values, a few µs more).
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable, Sequence

import mujoco
import numpy as np
from numpy.typing import NDArray

Gather = Callable[[NDArray[np.float64]], None]
"""Fills its argument (a float64 vector) with the values it was built for, in order."""


def _address(a: NDArray[np.float64]) -> int:
    return int(a.__array_interface__["data"][0])


def gatherer(
    data: mujoco.MjData, fields: Sequence[tuple[str, NDArray[np.intp]]], flat: bool = True
) -> Gather:
    """A function copying ``getattr(data, name)[index]`` for each field, concatenated.

    ``flat=False`` forces the one-take-per-field fallback (tests compare the two).
    """
    arrays = [(np.asarray(getattr(data, name)), np.asarray(index, dtype=np.intp))
              for name, index in fields]
    if flat:
        flat_view = _buffer_view(data, [a for a, _ in arrays])
        if flat_view is not None:
            start = _address(flat_view)
            indices = np.concatenate(
                [(_address(a) - start) // 8 + index for a, index in arrays]
            ).astype(np.intp)
            take = flat_view.take
            owner = data  # the view does not own MjData's memory: keep it alive with the view

            def gather_flat(out: NDArray[np.float64]) -> None:
                take(indices, out=out, mode="clip")  # "clip": numpy buffers out otherwise

            gather_flat.data = owner  # type: ignore[attr-defined]

            return gather_flat
    bounds = np.cumsum([0] + [len(index) for _, index in arrays])
    parts = [(a.take, index, slice(int(lo), int(hi)))
             for (a, index), lo, hi in zip(arrays, bounds[:-1], bounds[1:], strict=True)]

    def gather_split(out: NDArray[np.float64]) -> None:
        for take, index, where in parts:
            take(index, out=out[where], mode="clip")

    return gather_split


def _buffer_view(
    data: mujoco.MjData, arrays: Sequence[NDArray[np.float64]]
) -> NDArray[np.float64] | None:
    """A float64 view of ``data``'s buffer if every array lies inside it, 8-byte aligned."""
    start = _address(np.asarray(data.qpos))
    size = int(data.nbuffer) // 8
    for a in arrays:
        offset = _address(a) - start
        if (a.dtype != np.float64 or not a.flags.c_contiguous or offset < 0 or offset % 8
                or offset // 8 + a.size > size):
            return None
    block = (ctypes.c_double * size).from_address(start)
    return np.ctypeslib.as_array(block)


__all__ = ["Gather", "gatherer"]
