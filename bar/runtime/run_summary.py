"""What a ``bar run`` session did: motor fault lines, the ``--summary`` JSON, the verdict.

:class:`RunRecorder` runs after every tick (outside the tick's work): it prints each
motor fault once, when it begins, changes or ends (``motor fault: left_knee (can0 id 0x04
DM10010L): reports overcurrent (Damiao state 0xA)``), and keeps the safety monitor's
events. :func:`build_summary` turns the run into the ``--summary`` fields:

``transitions``, ``final_state``, ``ended``, ``ticks``, ``achieved_rate_hz``,
``overruns``, ``missed_periods``, ``jitter_us`` and ``tick_work_us`` (``p50``, ``p99``,
``max``), ``safety_events``, ``motor_faults`` (how many began) and ``motor_fault_events``,
``buses`` (per bus: ``sent``, ``received``, ``late``, ``missed``, ``unknown_id``,
``bad_length``, ``send_errors``), ``script`` (each action, its time and answer),
``refused`` (intents the mode manager refused), ``script_complete``, ``host_tuning``
(what took effect: scheduling, affinity, memory, gc, the simulated firmware's placement),
``exit_report`` (exit motor mode), ``exit_code`` and ``verdict``.

:func:`verdict`: a scripted session whose intents were refused, or whose script did not
reach its end, did not do what it was asked: one closing line says so and the exit status
is :data:`EXIT_NOT_AS_ASKED`.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from bar.hardware.base import (
    FaultEventLike,
    Hardware,
    HasBusCounters,
    HasExitReport,
    HasFirmwareSimulation,
    HasMotorFaults,
)
from bar.runtime.pacer import RealtimeReport
from bar.runtime.script import ScriptEvent, ScriptRunner
from bar.runtime.stack import Stack
from bar.runtime.wall import WallRunResult

EXIT_NOT_AS_ASKED = 4
"""Exit status of a session that ran but did not do what its script asked."""


class RunRecorder:
    """After-tick hook: print motor faults once each, keep safety events."""

    def __init__(self, stack: Stack, say: Callable[[str], None]) -> None:
        self.stack = stack
        self.say = say
        self.safety_events: list[dict[str, Any]] = []
        self._faults_seen = stack.safety.fault_count
        hw = stack.hardware
        self._history: Sequence[FaultEventLike] | None = (
            hw.faults.history if isinstance(hw, HasMotorFaults) else None)
        self._printed = 0 if self._history is None else len(self._history)

    def __call__(self, t: float) -> None:
        """Check for new events (cheap when nothing changed: two comparisons)."""
        safety = self.stack.safety
        if safety.fault_count != self._faults_seen:
            self._faults_seen = safety.fault_count
            self.safety_events.append({"t": round(t, 6), "message": safety.status.message})
        history = self._history
        if history is not None and len(history) != self._printed:
            for event in history[self._printed:]:
                self.say(f"{event.t:8.3f} s  {event.line()}")
            self._printed = len(history)

    def motor_fault_events(self) -> list[dict[str, Any]]:
        """Every recorded motor fault change, as JSON-ready data."""
        return [{"t": round(e.t, 6), "joint": e.joint, "motor": e.motor, "message": e.message}
                for e in (self._history or [])]


def host_tuning(realtime: RealtimeReport | None, result: WallRunResult | None,
                hardware: Hardware) -> dict[str, str]:
    """What real-time tuning took effect, in words."""
    if realtime is None:
        out = {"scheduling": "not asked (--no-realtime)", "affinity": "not asked",
               "memory": "not asked"}
    else:
        out = {"scheduling": realtime.scheduling, "affinity": realtime.affinity,
               "memory": realtime.memory}
    gc_line = "paused for the run (gc.freeze, gc.disable)"
    if result is not None:
        gc_line += (f"; {result.stats.gc_collections} young-generation collections in idle "
                    "time")
    out["gc"] = gc_line
    if isinstance(hardware, HasFirmwareSimulation) and hardware.sim is not None:
        out["simulated_firmware"] = hardware.sim.placement or "not started"
    return out


def build_summary(
    stack: Stack,
    result: WallRunResult | None,
    recorder: RunRecorder,
    runner: ScriptRunner | None,
    realtime: RealtimeReport | None,
) -> dict[str, Any]:
    """The ``--summary`` fields (see the module docstring); ``verdict`` is added later."""
    mm = stack.mode_manager
    hw = stack.hardware
    summary: dict[str, Any] = {
        "transitions": [{"t": round(r.t, 6), "source": r.source, "target": r.target,
                         "event": r.event, "cause": r.cause} for r in mm.transitions],
        "final_state": mm.state,
        "ended": result.reason if result is not None else "error",
    }
    if result is not None:
        st = result.stats
        us = 1e6
        summary |= {
            "ticks": st.ticks, "achieved_rate_hz": round(st.rate_hz, 3),
            "overruns": st.overruns, "missed_periods": st.missed_periods,
            "jitter_us": {"p50": round(st.jitter_p50 * us, 1), "p99": round(st.jitter_p99 * us, 1),
                          "max": round(st.jitter_max * us, 1)},
            "tick_work_us": {"p50": round(st.work_p50 * us, 1), "p99": round(st.work_p99 * us, 1),
                             "max": round(st.work_max * us, 1)},
        }
    else:
        summary |= {"ticks": 0, "achieved_rate_hz": 0.0, "overruns": 0, "missed_periods": 0,
                    "jitter_us": {"p50": 0.0, "p99": 0.0, "max": 0.0},
                    "tick_work_us": {"p50": 0.0, "p99": 0.0, "max": 0.0}}
    fault_events = recorder.motor_fault_events()
    summary |= {
        "safety_events": recorder.safety_events,
        "motor_faults": sum(1 for e in fault_events if e["message"]),
        "motor_fault_events": fault_events,
        "buses": hw.bus_counters() if isinstance(hw, HasBusCounters) else {},
        "script": ([{"t": round(r.t, 6), "action": str(r.event), "result": r.message}
                    for r in runner.results] if runner is not None else []),
        "refused": [{"t": round(when, 6), "intent": intent, "reason": reason}
                    for when, intent, reason in mm.refusals],
        "script_complete": runner.done if runner is not None else True,
        "host_tuning": host_tuning(realtime, result, hw),
        "exit_report": hw.exit_report if isinstance(hw, HasExitReport) else "",
    }
    if isinstance(hw, HasFirmwareSimulation) and hw.sim is not None and hw.sim.pids:
        summary["firmware_pids"] = hw.sim.pids
    return summary


def verdict(summary: dict[str, Any], scripted: bool) -> tuple[str, int]:
    """The closing line and exit status for what the session did (0 when as asked)."""
    refused = summary["refused"]
    if scripted and refused:
        what = "; ".join(f"{r['intent']} at {r['t']:.3f} s ({r['reason']})" for r in refused)
        return (f"session: not as asked: {len(refused)} intent"
                f"{'s' if len(refused) != 1 else ''} refused: {what}", EXIT_NOT_AS_ASKED)
    if scripted and not summary["script_complete"]:
        done = len(summary["script"])
        return (f"session: not as asked: the script did not reach its end ({done} actions "
                f"performed before the run ended: {summary['ended']})", EXIT_NOT_AS_ASKED)
    if scripted:
        return (f"session: as asked: {len(summary['script'])} script actions performed, final "
                f"state {summary['final_state']}", 0)
    return f"session: ended ({summary['ended']}) in {summary['final_state']}", 0


def write_summary(path: str, summary: dict[str, Any]) -> None:
    """Write the summary as JSON (an OSError is the caller's to report)."""
    Path(path).write_text(json.dumps(summary, indent=2, default=str) + "\n")


def shift_script(events: list[ScriptEvent], t0: float) -> list[ScriptEvent]:
    """The script with its times counted from ``t0`` (when the loop started ticking).

    Bringing motors up takes a while (a firmware process to start, enter-motor-mode tries),
    more on a loaded machine: a script counted from when the stack was built would fire
    its first actions all at once.
    """
    return [replace(e, t=e.t + t0) for e in events]


def start_lines(stack: Stack) -> list[str]:
    """Lines printed once the motors are up (where the simulated firmware runs)."""
    hw = stack.hardware
    placement = hw.sim.placement if isinstance(hw, HasFirmwareSimulation) and hw.sim else ""
    return [f"firmware: {placement}"] if placement else []


def finish_session(
    stack: Stack,
    result: WallRunResult,
    recorder: RunRecorder,
    runner: ScriptRunner | None,
    realtime: RealtimeReport | None,
    summary_path: str | None,
    say: Callable[[str], None],
    forced: int | None = None,
) -> int:
    """Print the closing line, write ``--summary``; the exit status.

    ``forced``: the status the run already has (130 after Ctrl-C, 128+N after a signal),
    which the verdict does not override.
    """
    summary = build_summary(stack, result, recorder, runner, realtime)
    line, code = verdict(summary, runner is not None)
    if forced is not None:
        code = forced
        line = f"session: ended early ({result.reason})"
    summary["verdict"] = line
    summary["exit_code"] = code
    say(line)
    if summary_path:
        try:
            write_summary(summary_path, summary)
        except OSError as exc:
            say(f"bar run: cannot write the summary to {summary_path}: {exc.strerror or exc}")
            return code or 1
        say(f"summary: {summary_path}")
    return code
