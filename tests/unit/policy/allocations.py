"""Peak allocation of a repeated call, for the tests that a hot path allocates no array.

numpy reports every array's data to tracemalloc and every ndarray object (a view too) is a
Python allocation, so an array made and dropped inside a call shows in the peak.
"""

from __future__ import annotations

import sys
import tracemalloc
from collections.abc import Callable

import numpy as np

EMPTY_ARRAY = sys.getsizeof(np.empty(0))
"""The bytes of the smallest ndarray object: one more than the step may allocate."""

def peak_above_start(step: Callable[[int], object], steps: int) -> int:
    """Peak bytes allocated above the starting level while calling ``step`` ``steps`` times,
    less what the same loop around a step that does nothing shows (the harness's own)."""
    return _peak(step, steps) - _peak(lambda k: None, steps)


def _peak(step: Callable[[int], object], steps: int) -> int:
    for k in range(20):  # warm-up: lazy state outside the measurement
        step(k)
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        base, _ = tracemalloc.get_traced_memory()
        for k in range(steps):
            step(k)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return peak - base
