"""A scripted session on a stack, and the summary of what happened.

``run_session`` ticks the loop until the operator quits, the script is done and the
duration has passed, or the duration runs out; it records every transition with its time
and cause, the time spent in each mode, the standby pose error when standby finished,
safety events, control overruns and the real-time factor. Ctrl-C ends the run early
with the summary (and any recording) still written.

``interrupt`` is polled every tick: a command that handles signals itself (``bar sim``:
:mod:`bar.cli.stops`) ends the run there, between two ticks, instead of having an
exception land wherever the signal did — inside a recorder's write, say.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from bar.controllers import StandbyController
from bar.runtime.loop import ControlLoop
from bar.runtime.pacer import Pacer
from bar.runtime.piano_session import PianoSession
from bar.runtime.script import ScriptEvent, ScriptRunner
from bar.transport.zenoh_bridge import bridge_counters

DEFAULT_SCRIPT = "1.0:damp,2.0:load,6.5:start_locomotion,8.5:damp,9.5:quit"
"""The operator's usual session: zero torque, DAMP, LOAD, standby (4 s), START, DAMP, QUIT."""
DEFAULT_MAX_DURATION_S = 60.0
STOP_GRACE_TICKS = 3


@dataclass
class SessionSummary:
    """What a session did; ``as_dict`` is the ``--summary`` JSON."""

    transitions: list[dict[str, Any]]
    final_state: str
    sim_time_s: float
    wall_time_s: float
    real_time_factor: float
    update_rate: float
    standby_pose_error_rad: float | None
    time_in_mode_s: dict[str, float]
    safety_events: list[dict[str, Any]]
    control_overruns: int
    script: list[dict[str, Any]]
    fallbacks: list[dict[str, Any]]
    interrupted: bool = False
    stopped_by: str = ""
    """The signal that ended the run early (``SIGINT``, ``SIGTERM``), if one did."""
    error: str = ""
    mode_manager_failure: str = ""
    base: dict[str, Any] | None = None
    """What a simulated floating base did (``bar sim``; see docs/sim.md); None otherwise."""
    piano: dict[str, Any] | None = None
    """The piano score (F1, precision, recall, presses; docs/policies.md); None otherwise."""
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-ready data."""
        return asdict(self)


class _Observer:
    """After-write hook: standby pose error at finish, safety events, time in mode."""

    def __init__(self, loop: ControlLoop) -> None:
        self.loop = loop
        stack = loop.stack
        controllers = [stack.manager.controller(i.name) for i in stack.manager.list_controllers()]
        self.standby = next((c for c in controllers if isinstance(c, StandbyController)), None)
        self._was_finished = False
        self.pose_error: float | None = None
        self.safety_events: list[dict[str, Any]] = []
        self._faults_seen = stack.safety.fault_count
        self.time_in_mode: dict[str, float] = {}

    def __call__(self, t: float) -> None:
        stack = self.loop.stack
        state = stack.mode_manager.state
        self.time_in_mode[state] = self.time_in_mode.get(state, 0.0) + self.loop.period
        standby = self.standby
        if standby is not None and standby.lifecycle_state.value == "active":
            if standby.is_finished and not self._was_finished:
                q = stack.hardware.state.position
                self.pose_error = float(np.max(np.abs(q - standby.poses[-1])))
            self._was_finished = standby.is_finished
        else:
            self._was_finished = False
        if stack.safety.fault_count != self._faults_seen:
            self._faults_seen = stack.safety.fault_count
            self.safety_events.append({"t": round(t, 6), "message": stack.safety.status.message})


def run_session(
    loop: ControlLoop,
    script: list[ScriptEvent],
    duration: float | None = None,
    realtime: bool = False,
    progress: Callable[[float, float, str], None] | None = None,
    stop_check: Callable[[], str] | None = None,
    interrupt: Callable[[], str] | None = None,
) -> SessionSummary:
    """Run ``script`` on ``loop``; see the module docstring for when it stops.

    ``stop_check`` is called every tick; a non-empty answer ends the run with that error
    (``bar sim`` uses it to stop on an unstable simulation). ``interrupt`` too: a
    non-empty answer (the signal's name) ends it as interrupted.
    """
    stack = loop.stack
    runner = ScriptRunner(script, stack)
    observer = _Observer(loop)
    loop.before_update.append(runner)
    loop.after_write.append(observer)
    piano = PianoSession.attach(loop)  # a simulated keyboard: key states out, presses scored
    if not loop._started:
        loop.start()
    end = duration if duration is not None else max(
        (e.t for e in script), default=0.0) + 1.0
    if duration is None:
        end = min(end, DEFAULT_MAX_DURATION_S)
    period = loop.period
    ticks = round(end / period)
    overruns = 0
    interrupted = False
    stopped_by = ""
    error = ""
    wall0 = time.perf_counter()
    next_progress = 0.0
    stop_at: int | None = None
    pacer = Pacer(period) if realtime else None
    if pacer is not None:
        pacer.start()
    try:
        for k in range(ticks):
            if loop.finished or (stop_at is not None and k >= stop_at):
                break
            if interrupt is not None and (stopped_by := interrupt()):
                interrupted = True
                break
            loop.tick()
            if stop_at is None and stop_check is not None and (error := stop_check()):
                # A few more ticks so the safety monitor reports it and the chart goes soft.
                stop_at = k + 1 + STOP_GRACE_TICKS
            if pacer is not None and pacer.wait():
                overruns += 1
            t = stack.clock.now()
            if progress is not None and t >= next_progress:
                next_progress = t + 0.1
                progress(t, end, stack.mode_manager.state)
    except KeyboardInterrupt:
        interrupted = True
        stopped_by = "SIGINT"
    finally:
        loop.before_update.remove(runner)
        loop.after_write.remove(observer)
        if piano is not None:
            piano.detach()
    wall = time.perf_counter() - wall0
    sim_time = stack.clock.now()
    mm = stack.mode_manager
    extra: dict[str, Any] = {"pacing": pacer.stats().values()} if pacer is not None else {}
    transport = bridge_counters(stack.bus)  # what the stack's Zenoh bridges let in or refused
    if transport:
        extra["transport"] = transport
    return SessionSummary(
        transitions=[
            {"t": round(r.t, 6), "from": r.source, "to": r.target, "event": r.event,
             "cause": r.cause}
            for r in mm.transitions
        ],
        final_state=mm.state,
        sim_time_s=round(sim_time, 6),
        wall_time_s=round(wall, 6),
        real_time_factor=round(sim_time / wall, 3) if wall > 0 else math.inf,
        update_rate=stack.update_rate,
        standby_pose_error_rad=observer.pose_error,
        time_in_mode_s={k: round(v, 6) for k, v in observer.time_in_mode.items()},
        safety_events=observer.safety_events,
        control_overruns=overruns,
        script=[{"t": r.t, "event": str(r.event), "result": r.message} for r in runner.results],
        fallbacks=[{"t": f.time, "failed": f.failed, "reason": f.reason,
                    "activated": list(f.activated)} for f in loop.fallbacks],
        interrupted=interrupted,
        stopped_by=stopped_by,
        error=error,
        piano=piano.summary() if piano is not None else None,
        extra=extra,
        mode_manager_failure=loop.mode_manager_failure,
    )
