"""Keeping a loop's period on the wall clock, and what it cost.

::

    pacer = Pacer(0.002)                  # 500 Hz
    report = request_realtime()           # SCHED_FIFO + one CPU where permitted; says if not
    print("\\n".join(report.lines()))
    with gc_paused():                     # no automatic garbage collection in the loop
        pacer.start()
        while running:
            loop.tick()
            pacer.wait()                  # True when the tick overran its period
    print("\\n".join(pacer.stats().lines()))

**Waiting** sleeps until ``spin_s`` (default 200 µs) before the deadline, then spins on
``time.perf_counter`` for the rest, because a sleep can wake tens of µs late. Deadlines
lie on a fixed grid, ``t0 + k·period``, so small delays do not accumulate. A tick that ends
after its deadline is an **overrun**: the next tick starts at once, and if whole periods
were lost they are dropped (counted in ``missed_periods``), not run in a burst.

**Jitter** is how far each wake-to-wake period is from the nominal one, ``|T_k − T|``;
:meth:`Pacer.stats` gives its p50, p99 (over the last ``window`` periods) and its max (over
the whole run), with the work time of a tick (wake to ``wait``) alongside.

**Garbage collection**: :func:`gc_paused` collects once, freezes everything allocated so
far (``gc.freeze``: the stack's objects are never scanned again) and disables automatic
collection, so a collection can never start in the middle of a tick. Objects in cycles
made while running are collected by :meth:`Pacer.wait`, youngest generation only, in the
idle part of a period when at least ``gc_slack_s`` remains before the deadline and the
young generation holds more than its usual threshold — never during a tick's work.

**Real time**: :func:`request_realtime` asks for SCHED_FIFO (default priority 80) and pins
the calling thread to one CPU (default: the last one the process may use), and locks the
process's memory; each step that is not permitted is reported in plain words and the
loop runs anyway.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import math
import os
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager, suppress
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class PacerStats:
    """What a paced loop achieved. Times in seconds."""

    period: float
    ticks: int
    elapsed: float
    rate_hz: float
    jitter_p50: float
    jitter_p99: float
    jitter_max: float
    work_p50: float
    work_p99: float
    work_max: float
    overruns: int
    missed_periods: int
    gc_collections: int

    def lines(self) -> list[str]:
        """A human report."""
        us = 1e6
        return [
            f"loop: {self.ticks} ticks in {self.elapsed:.3f} s = {self.rate_hz:.2f} Hz "
            f"(target {1.0 / self.period:g} Hz)",
            f"period jitter: p50 {self.jitter_p50 * us:.0f} µs, p99 {self.jitter_p99 * us:.0f} "
            f"µs, max {self.jitter_max * us:.0f} µs",
            f"tick work: p50 {self.work_p50 * us:.0f} µs, p99 {self.work_p99 * us:.0f} µs, "
            f"max {self.work_max * us:.0f} µs of {self.period * us:.0f} µs",
            f"overruns: {self.overruns} ({self.missed_periods} whole periods dropped); "
            f"gc: {self.gc_collections} young-generation collections in idle time",
        ]

    def values(self) -> dict[str, float]:
        """Name → value (µs for times), for /diagnostics."""
        us = 1e6
        return {
            "rate_hz": self.rate_hz, "ticks": float(self.ticks),
            "jitter_p50_us": self.jitter_p50 * us, "jitter_p99_us": self.jitter_p99 * us,
            "jitter_max_us": self.jitter_max * us, "work_p99_us": self.work_p99 * us,
            "work_max_us": self.work_max * us, "overruns": float(self.overruns),
            "missed_periods": float(self.missed_periods),
        }


class Pacer:
    """Paces a loop at ``period_s`` on the wall clock (see the module docstring)."""

    def __init__(
        self,
        period_s: float,
        spin_s: float = 200e-6,
        window: int = 1 << 16,
        gc_slack_s: float = 500e-6,
        clock: Callable[[], float] = time.perf_counter,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        if not period_s > 0 or not math.isfinite(period_s):
            raise ValueError(f"period must be a positive number of seconds, got {period_s}")
        self.period = period_s
        self.spin = spin_s
        self.gc_slack = gc_slack_s
        self._clock = clock
        self._sleep = sleep
        self._periods = np.zeros(window)
        self._work = np.zeros(window)
        self._n = 0
        self._t0 = 0.0
        self._k = 0
        self._last_wake = 0.0
        self._jitter_max = 0.0
        self._work_max = 0.0
        self.overruns = 0
        self.missed_periods = 0
        self.gc_collections = 0
        self._gc_threshold = max(1, gc.get_threshold()[0])

    def start(self) -> None:
        """Start the grid now: the first deadline is one period away."""
        self._t0 = self._last_wake = self._clock()
        self._k = 1
        self._n = 0

    @property
    def next_deadline(self) -> float:
        """When the next tick is due (clock seconds)."""
        return self._t0 + self._k * self.period

    def wait(self) -> bool:
        """Wait for the next deadline; True if it had already passed (an overrun)."""
        now = self._clock()
        work = now - self._last_wake
        deadline = self.next_deadline
        if now >= deadline:
            self.overruns += 1
            lost = int((now - deadline) // self.period)
            self.missed_periods += lost
            self._k += lost + 1
            wake = now
        else:
            if (deadline - now > self.gc_slack and not gc.isenabled()
                    and gc.get_count()[0] > self._gc_threshold):
                gc.collect(0)
                self.gc_collections += 1
            remaining = deadline - self.spin - self._clock()
            if remaining > 0:
                self._sleep(remaining)
            wake = self._clock()
            while wake < deadline:
                wake = self._clock()
            self._k += 1
        self._record(wake - self._last_wake, work)
        self._last_wake = wake
        return now >= deadline

    def _record(self, period: float, work: float) -> None:
        i = self._n % len(self._periods)
        jitter = abs(period - self.period)
        self._periods[i] = jitter
        self._work[i] = work
        self._n += 1
        if jitter > self._jitter_max:
            self._jitter_max = jitter
        if work > self._work_max:
            self._work_max = work

    def stats(self, last: int | None = None) -> PacerStats:
        """Figures so far; percentiles over the last ``last`` periods (default: the window)."""
        size = len(self._periods)
        n = min(self._n, size, last if last is not None else size)
        end = self._n % size
        if n <= end:
            jitter, work = self._periods[end - n:end], self._work[end - n:end]
        else:
            jitter = np.concatenate((self._periods[end - n:], self._periods[:end]))
            work = np.concatenate((self._work[end - n:], self._work[:end]))
        elapsed = self._last_wake - self._t0
        j50, j99 = _percentiles(jitter)
        w50, w99 = _percentiles(work)
        return PacerStats(
            self.period, self._n, elapsed, self._n / elapsed if elapsed > 0 else 0.0,
            float(j50), float(j99), self._jitter_max, float(w50), float(w99), self._work_max,
            self.overruns, self.missed_periods, self.gc_collections,
        )


def _percentiles(a: np.ndarray) -> tuple[float, float]:
    """p50 and p99 by nearest rank (np.percentile imports lazily on first use: slow)."""
    n = len(a)
    if n == 0:
        return 0.0, 0.0
    s = np.sort(a)
    return float(s[round(0.50 * (n - 1))]), float(s[round(0.99 * (n - 1))])


@dataclass(frozen=True, slots=True)
class RealtimeReport:
    """What :func:`request_realtime` obtained, in words."""

    scheduling: str
    affinity: str
    memory: str
    scheduling_ok: bool
    affinity_ok: bool
    memory_ok: bool

    def lines(self) -> list[str]:
        """One line each."""
        return [f"real-time scheduling: {self.scheduling}", f"CPU affinity: {self.affinity}",
                f"memory: {self.memory}"]


_MCL_CURRENT, _MCL_FUTURE = 1, 2


def request_realtime(priority: int = 80, cpu: int | None = None,
                     lock_memory: bool = True) -> RealtimeReport:
    """Ask for SCHED_FIFO at ``priority``, pin to ``cpu``, lock memory; report each plainly."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        sched, sched_ok = f"SCHED_FIFO priority {priority}", True
    except PermissionError:
        sched, sched_ok = ("not permitted (needs root, CAP_SYS_NICE or an rtprio limit in "
                           "/etc/security/limits.conf); running with normal scheduling"), False
    except (AttributeError, OSError, ValueError) as exc:
        sched, sched_ok = f"not available here ({exc}); running with normal scheduling", False
    try:
        cpus = sorted(os.sched_getaffinity(0))
        target = cpus[-1] if cpu is None else cpu
        if target not in cpus:
            aff, aff_ok = (f"CPU {target} is not one this process may use ({cpus}); "
                           "not pinned"), False
        else:
            os.sched_setaffinity(0, {target})
            aff, aff_ok = f"pinned to CPU {target} (of {len(cpus)})", True
    except (AttributeError, OSError) as exc:
        aff, aff_ok = f"not permitted or not available ({exc}); not pinned", False
    mem, mem_ok = "not locked (not asked)", False
    if lock_memory:
        mem, mem_ok = _lock_memory()
    return RealtimeReport(sched, aff, mem, sched_ok, aff_ok, mem_ok)


def _lock_memory() -> tuple[str, bool]:
    name = ctypes.util.find_library("c")
    if not name:
        return "not locked (no C library found)", False
    try:
        libc = ctypes.CDLL(name, use_errno=True)
        if libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) != 0:
            err = ctypes.get_errno()
            return (f"not locked ({os.strerror(err)}; needs CAP_IPC_LOCK or a memlock "
                    "limit); page faults may add latency"), False
    except (OSError, AttributeError) as exc:
        return f"not locked ({exc})", False
    return "locked (mlockall)", True


def release_realtime() -> None:
    """Back to normal scheduling for the calling thread (best effort)."""
    with suppress(AttributeError, OSError):
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


@contextmanager
def gc_paused() -> Iterator[None]:
    """Collect, freeze, and disable automatic garbage collection for the block."""
    was_enabled = gc.isenabled()
    gc.collect()
    gc.freeze()
    gc.disable()
    try:
        yield
    finally:
        gc.unfreeze()
        if was_enabled:
            gc.enable()
