"""Keeping the motors answered between the driver's start and the loop's first tick."""

from __future__ import annotations

import threading
import time
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray


class KeptBuses(Protocol):
    """What the keeper uses of the driver (:class:`~bar.hardware.mit.driver.MitCanHardware`):
    a protocol, so this module needs no import of the driver that imports it."""

    _replied: NDArray[np.bool_]
    _window: float
    _written: bool

    def _send_frames(self) -> Any: ...

    def _collect(self, deadline: float) -> Any: ...

KEEP_PERIOD_S = 0.01
"""How often the keeper re-sends the held commands (well inside any CAN watchdog)."""
KEEP_AT_MOST_S = 5.0
"""How long the keeper keeps the motors answered if the loop never ticks."""
_now = time.perf_counter


class Keeper:
    """Between ``start`` and the loop's first write, keep the motors answered.

    The caller may take a while to tick after ``start`` (building the rest of the run, a
    full garbage collection before gc is paused, a slow first import): firmware with a
    CAN watchdog would take that silence for a dead master and leave motor mode, and the
    first tick would find every motor faulted. A thread re-sends the zero-torque commands
    the motors hold every :data:`KEEP_PERIOD_S` and takes their replies — for at most
    :data:`KEEP_AT_MOST_S`, so that a caller that never ticks still lets the watchdog do
    its job. The first read, write or stop ends it (and waits for it) before touching the
    buses.
    """

    def __init__(self, hw: KeptBuses) -> None:
        self.hw = hw
        self.sent = 0
        self.lock = threading.Lock()
        """Held while the keeper uses the buses (a read in the meantime waits for it)."""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="mit-can-keeper", daemon=True)

    def start(self) -> None:
        """Start keeping."""
        self._thread.start()

    @property
    def alive(self) -> bool:
        """Whether the thread still runs."""
        return self._thread.is_alive()

    def stop(self) -> None:
        """Stop and wait for the thread (idempotent)."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()

    def _run(self) -> None:
        hw = self.hw
        end = _now() + KEEP_AT_MOST_S
        while not self._stop.wait(KEEP_PERIOD_S) and _now() < end:
            with self.lock:
                if self._stop.is_set():
                    break
                hw._replied[:] = False
                hw._send_frames()
                hw._collect(_now() + hw._window)
                hw._written = True  # what the next read decodes is an answer to this
                self.sent += 1
        with self.lock:
            hw._written = False  # the next read asks once more, so its state is fresh

