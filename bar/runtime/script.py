"""Scripted sessions: ``"1.0:damp,2.0:load,3.0:fault:tilt"`` → events at control times.

An entry is ``TIME:ACTION``, TIME in seconds of control time (simulated in ``bar sim``,
since start in ``bar run``). Actions:

* an intent — ``damp``, ``load``, ``start_remote``, ``start_locomotion``, ``quit`` — sent
  through the trigger service, as ``bar mode INTENT`` would;
* ``joy:B[+B...]`` — press those gamepad buttons (indices) for 0.1 s, e.g. ``joy:4+0``;
* ``fault:KIND`` — inject a safety fault (``tilt``, ``position_limit``, ``motor_fault``, or
  any word) until ``clear[:KIND]``;
* ``release`` — let go of the simulated support of a floating base (``hardware.support``);
* ``cmd_vel:VX:VY:WZ`` — request the base velocity [vx (m/s), vy (m/s), yaw rate (rad/s)]
  on ``/cmd_vel``, as ``bar mode cmd_vel`` would (clamped and gated by the mode manager:
  zero again after the next transition).
* ``expect_fall`` — from then on a fall of the floating base is expected: still a safety
  fault, but it does not end the run or make it fail (``bar sim``).

The runner also applies the support's rule: with ``hardware.support.release_on_states``,
the support is released on the first tick the statechart is in one of those states (or
inside one of them, for a compound state).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

from bar.errors import BarError
from bar.hardware.base import Hardware, WatchesFloatingBase
from bar.hardware.mujoco_spec import MujocoHardwareSpec
from bar.modes.spec import Intent
from bar.msgs import Header, Joy
from bar.policy.command import twist
from bar.runtime.stack import Stack
from bar.topics import CMD_VEL, JOY, mode_trigger

log = logging.getLogger(__name__)
INTENTS = tuple(i.value for i in Intent)
JOY_PRESS_S = 0.1
JOY_BUTTONS = 11


class ScriptError(BarError):
    """A session script that cannot be read."""


@dataclass(frozen=True, slots=True)
class ScriptEvent:
    """One scripted action at ``t`` seconds."""

    t: float
    action: str
    """``intent``, ``joy``, ``fault``, ``clear``, ``release``, ``expect_fall`` or ``cmd_vel``."""
    arg: str = ""
    buttons: tuple[int, ...] = ()
    velocity: tuple[float, float, float] | None = None

    def __str__(self) -> str:
        if self.action == "intent":
            return f"{self.t:g}:{self.arg}"
        if self.action == "joy":
            return f"{self.t:g}:joy:{'+'.join(map(str, self.buttons))}"
        if self.action == "cmd_vel" and self.velocity is not None:
            return f"{self.t:g}:cmd_vel:" + ":".join(f"{v:g}" for v in self.velocity)
        return f"{self.t:g}:{self.action}" + (f":{self.arg}" if self.arg else "")


def parse_script(text: str) -> list[ScriptEvent]:
    """Parse a script; raise :class:`ScriptError` naming the bad entry."""
    events: list[ScriptEvent] = []
    for raw in (e.strip() for e in text.split(",")):
        if not raw:
            continue
        time_text, sep, rest = raw.partition(":")
        try:
            t = float(time_text)
        except ValueError:
            raise ScriptError(
                f"script entry {raw!r}: {time_text!r} is not a time in seconds"
            ) from None
        if not sep or not rest or t < 0 or t != t:
            raise ScriptError(f"script entry {raw!r}: expected TIME:ACTION with TIME >= 0")
        kind, _, arg = rest.partition(":")
        if kind in INTENTS and not arg:
            events.append(ScriptEvent(t, "intent", kind))
        elif kind == "joy":
            try:
                buttons = tuple(int(b) for b in arg.split("+"))
            except ValueError:
                raise ScriptError(
                    f"script entry {raw!r}: joy needs button indices like joy:4+0"
                ) from None
            if not buttons or any(b < 0 or b >= JOY_BUTTONS for b in buttons):
                raise ScriptError(f"script entry {raw!r}: buttons must be in 0..{JOY_BUTTONS - 1}")
            events.append(ScriptEvent(t, "joy", buttons=buttons))
        elif kind == "fault" and arg:
            events.append(ScriptEvent(t, "fault", arg))
        elif kind == "clear":
            events.append(ScriptEvent(t, "clear", arg))
        elif kind in ("release", "expect_fall") and not arg:
            events.append(ScriptEvent(t, kind))
        elif kind == "cmd_vel":
            events.append(ScriptEvent(t, "cmd_vel", velocity=_velocity(raw, arg)))
        else:
            raise ScriptError(
                f"script entry {raw!r}: unknown action {rest!r}; use an intent "
                f"({', '.join(INTENTS)}), joy:B+B, fault:KIND, clear[:KIND], release, "
                "expect_fall or cmd_vel:VX:VY:WZ"
            )
    return sorted(events, key=lambda e: e.t)


def _velocity(raw: str, arg: str) -> tuple[float, float, float]:
    parts = arg.split(":")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ScriptError(f"script entry {raw!r}: cmd_vel needs three numbers, "
                          "cmd_vel:VX:VY:WZ (m/s, m/s, rad/s), e.g. 5.0:cmd_vel:0.5:0:0")
    return values[0], values[1], values[2]


@dataclass
class ScriptResult:
    """What one scripted event did."""

    event: ScriptEvent
    t: float
    message: str


@dataclass
class ScriptRunner:
    """A loop hook that performs each event when its time comes."""

    events: list[ScriptEvent]
    stack: Stack
    results: list[ScriptResult] = field(default_factory=list)
    _next: int = 0
    _release_at: float | None = None
    _release_states: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        bus = self.stack.bus
        self._joy = bus.publisher(JOY.name, JOY.qos)
        self._cmd_vel = bus.publisher(CMD_VEL.name, CMD_VEL.qos)
        self._release_states = release_states(self.stack)

    @property
    def done(self) -> bool:
        """Whether every event was performed."""
        return self._next >= len(self.events) and self._release_at is None

    def __call__(self, t: float) -> None:
        """Perform the events due at ``t`` (register with ``ControlLoop.before_update``)."""
        if self._release_at is not None and t >= self._release_at:
            self._joy.publish(Joy(Header(t), [0.0] * 8, [0] * JOY_BUTTONS))
            self._release_at = None
        if self._release_states and self.stack.mode_manager.state in self._release_states:
            self._release_states = frozenset()
            state = self.stack.mode_manager.state
            message = _hardware_release(self.stack.hardware, t, f"entered {state}")
            log.info("t = %.3f s: %s", t, message)
        while self._next < len(self.events) and self.events[self._next].t <= t + 1e-9:
            event = self.events[self._next]
            self._next += 1
            self.results.append(ScriptResult(event, t, self._perform(event, t)))

    def _perform(self, event: ScriptEvent, t: float) -> str:
        stack = self.stack
        if event.action == "intent":
            result = stack.bus.call(mode_trigger(event.arg))
            return str(result.message)
        if event.action == "joy":
            held = [1 if i in event.buttons else 0 for i in range(JOY_BUTTONS)]
            self._joy.publish(Joy(Header(t), [0.0] * 8, held))
            self._release_at = t + JOY_PRESS_S
            return f"pressed {'+'.join(map(str, event.buttons))}"
        if event.action == "fault":
            stack.safety.inject(event.arg)
            return f"fault {event.arg} injected"
        if event.action == "release":
            return _hardware_release(stack.hardware, t, "script")
        if event.action == "cmd_vel" and event.velocity is not None:
            self._cmd_vel.publish(twist(*event.velocity, stamp=t))
            return "cmd_vel " + " ".join(f"{v:g}" for v in event.velocity) + " requested"
        if event.action == "expect_fall":
            if not isinstance(stack.hardware, WatchesFloatingBase):
                return "refused: expect_fall needs simulated hardware with a floating base"
            return stack.hardware.expect_fall(t)
        stack.safety.clear_injected(event.arg or None)
        return f"cleared {event.arg or 'all injected faults'}"


def _hardware_release(hardware: Hardware, t: float, by: str) -> str:
    if not isinstance(hardware, WatchesFloatingBase):
        return "refused: release needs simulated hardware with a support (hardware.support)"
    return hardware.release_support(t, by)


def release_states(stack: Stack) -> frozenset[str]:
    """The leaf states whose entry releases the support (``hardware.support`` rule).

    Raises :class:`ScriptError` naming a state the statechart does not have.
    """
    spec = stack.loaded.config.hardware
    named = (list(spec.support.release_on_states)
             if isinstance(spec, MujocoHardwareSpec) and spec.support is not None else [])
    chart = stack.chart
    unknown = [s for s in named if s not in chart.states]
    if unknown:
        raise ScriptError(
            f"hardware.support.release_on_states: {unknown} are not states of the statechart "
            f"(its states: {sorted(chart.states)})"
        )
    leaves: set[str] = set()
    for sid in named:
        leaves.add(sid)
        leaves.update(chart.descendants(sid))
    return frozenset(leaves)
