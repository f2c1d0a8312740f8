"""Clocks: simulated (advanced by the loop, deterministic) or wall (monotonic)."""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    """Seconds since the stack started."""

    def now(self) -> float:
        """Current time, s."""


class SimClock:
    """Time that moves only when the loop advances it."""

    def __init__(self, start: float = 0.0) -> None:
        self._ticks = 0
        self._period = 0.0
        self._start = start
        self._now = start

    def now(self) -> float:
        """Simulated time, s."""
        return self._now

    def advance(self, period: float) -> None:
        """Move time forward by ``period`` seconds."""
        # Count ticks instead of summing floats so t = start + k·period stays exact-ish.
        if period != self._period:
            self._start, self._ticks, self._period = self._now, 0, period
        self._ticks += 1
        self._now = self._start + self._ticks * period


class WallClock:
    """``time.monotonic`` relative to construction."""

    def __init__(self) -> None:
        self._t0 = time.monotonic()

    def now(self) -> float:
        """Wall time since start, s."""
        return time.monotonic() - self._t0
