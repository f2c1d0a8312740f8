"""A stack on the wall clock: the control loop paced by a :class:`~bar.runtime.pacer.Pacer`.

:class:`WallClockRun` ticks a started :class:`~bar.runtime.loop.ControlLoop` until the
operator quits, ``duration`` seconds have passed since the loop started ticking (hardware
start-up, e.g. motors entering motor mode, is not counted), or Ctrl-C; after every
tick it calls ``after_tick`` (``bar run`` prints transitions there, outside the tick) and
once a second publishes :class:`~bar.msgs.DiagnosticArray` on
``/diagnostics``. Garbage collection is paused for the whole run (:func:`gc_paused`).
Stopping the hardware is the caller's job, in a ``finally``.
"""

from __future__ import annotations

import gc
from collections.abc import Callable
from dataclasses import dataclass

from bar.hardware.base import HasDiagnostics
from bar.msgs import DiagnosticArray, DiagnosticStatus, Header, Level
from bar.runtime.loop import ControlLoop
from bar.runtime.pacer import Pacer, PacerStats, gc_paused
from bar.topics import DIAGNOSTICS


@dataclass(frozen=True, slots=True)
class WallRunResult:
    """How a wall-clock run ended and what the loop achieved."""

    reason: str
    """``quit`` (the operator), ``duration``, or ``interrupted`` (Ctrl-C)."""
    stats: PacerStats


def freeze_heap() -> None:
    """Collect and freeze what exists, before the hardware starts.

    :func:`gc_paused` begins with a full collection, which holds the interpreter for as
    long as the heap is big (100s of ms in a large process). Done after motors entered
    motor mode, it would starve the driver's keep-alive and let their CAN watchdogs run
    out. After this, that collection only looks at what was made since.
    """
    gc.collect()
    gc.freeze()


class WallClockRun:
    """Ticks ``loop`` at its rate on the wall clock."""

    def __init__(
        self,
        loop: ControlLoop,
        pacer: Pacer | None = None,
        duration: float | None = None,
        after_tick: Callable[[float], None] | None = None,
        diagnostics_period_s: float = 1.0,
        interrupt: Callable[[], str] | None = None,
    ) -> None:
        self.loop = loop
        self.pacer = pacer or Pacer(loop.period)
        self.duration = duration
        self.after_tick = after_tick
        self.diagnostics_period = diagnostics_period_s
        self.interrupt = interrupt
        """Polled every tick; a non-empty answer ends the run with that reason (``bar run``:
        a signal came, see :mod:`bar.cli.stops`)."""
        self._pub = loop.stack.bus.publisher(DIAGNOSTICS.name, DIAGNOSTICS.qos)
        self._overruns_seen = 0

    def run(self) -> WallRunResult:
        """Run until quit, duration or Ctrl-C (the loop is started if it was not)."""
        loop = self.loop
        if not loop._started:
            freeze_heap()
            loop.start()
        clock = loop.stack.clock
        pacer = self.pacer
        next_diagnostics = clock.now() + self.diagnostics_period
        reason = "duration"
        self.diagnostics(clock.now())  # warm up (numpy's first percentile is slow)
        end = None if self.duration is None else clock.now() + self.duration
        self._overruns_seen = 0
        with gc_paused():
            pacer.start()
            try:
                while True:
                    if loop.finished:
                        reason = "quit"
                        break
                    if self.interrupt is not None and (stop := self.interrupt()):
                        reason = stop
                        break
                    t = clock.now()
                    if end is not None and t >= end:
                        break
                    loop.tick()
                    if self.after_tick is not None:
                        self.after_tick(t)
                    if t >= next_diagnostics:
                        next_diagnostics = t + self.diagnostics_period
                        self.publish_diagnostics(t)
                    pacer.wait()
            except KeyboardInterrupt:
                reason = "interrupted"
        return WallRunResult(reason, pacer.stats())

    def diagnostics(self, t: float) -> DiagnosticArray:
        """The loop's and the hardware's status now."""
        pacer = self.pacer
        recent = pacer.stats(last=max(1, round(self.diagnostics_period / pacer.period)))
        grew = pacer.overruns - self._overruns_seen
        self._overruns_seen = pacer.overruns
        loop_status = DiagnosticStatus(
            "loop", Level.WARN if grew else Level.OK,
            f"{recent.rate_hz:.1f} Hz, jitter p99 {recent.jitter_p99 * 1e6:.0f} µs, "
            f"{pacer.overruns} overruns ({grew} new)",
            recent.values() | {"overruns": float(pacer.overruns)},
        )
        status = [loop_status]
        hardware = self.loop.stack.hardware
        if isinstance(hardware, HasDiagnostics):
            values = hardware.diagnostics()
            state = hardware.state
            faulted = [f"{name}: {msg}" for name, bad, msg in
                       zip(hardware.joint_names, state.motor_fault, state.motor_fault_message,
                           strict=False) if bad]
            status.append(DiagnosticStatus(
                "hardware", Level.ERROR if faulted else Level.OK,
                "; ".join(faulted) if faulted else "ok", values))
        return DiagnosticArray(Header(t), status)

    def publish_diagnostics(self, t: float) -> None:
        """Publish :meth:`diagnostics` on ``/diagnostics``."""
        self._pub.publish(self.diagnostics(t))
