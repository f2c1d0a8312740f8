"""Hand the newest message from a non-real-time thread to the control loop.

Like ``realtime_tools::RealtimeBuffer``: the writer may wait for the lock, the real-time
reader never does. If the writer holds the lock at that instant, the reader gets the value
it read last time, which is at most one message old.
"""

from __future__ import annotations

import threading
from typing import Generic, TypeVar

T = TypeVar("T")


class RealtimeBuffer(Generic[T]):
    """A single slot: ``write`` from any thread, ``read`` from the control loop without blocking."""

    def __init__(self, initial: T | None = None) -> None:
        self._lock = threading.Lock()
        self._value: T | None = initial
        self._seen: T | None = initial
        self._writes = 0

    def write(self, value: T) -> None:
        """Replace the slot's content (non-real-time side; may block briefly)."""
        with self._lock:
            self._value = value
            self._writes += 1

    def read(self) -> T | None:
        """The newest value, or the previously read one if a write is in progress. Never blocks."""
        if self._lock.acquire(blocking=False):
            try:
                self._seen = self._value
            finally:
                self._lock.release()
        return self._seen

    @property
    def writes(self) -> int:
        """How many values were written since creation."""
        return self._writes

    def clear(self) -> None:
        """Empty the slot (non-real-time side)."""
        with self._lock:
            self._value = None
            self._seen = None
