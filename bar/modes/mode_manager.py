"""The mode manager node: joy, triggers, standby state and safety → statechart events.

It runs in the control thread, called by the loop every tick:

* :meth:`ModeManager.on_safety` — every tick, with the safety monitor's status. A non-OK
  status while the chart is in a stiff state sends ``safety_fault`` at once, so damping is
  active in the same tick the fault was detected.
* :meth:`ModeManager.on_fallback` — when the controller manager fell back; the chart
  follows with ``fallback`` events until it names the controller that is really active.
* :meth:`ModeManager.tick` — every tick, but does its work at ``tick_rate_hz``: joy
  samples, queued triggers from other threads, ``/control_mode`` telemetry.

Trigger services (``/bar/mode/<intent>``) are :meth:`ModeManager.trigger`; called from
another thread, the request waits for the control thread to handle it at its next tick.

Inputs from other processes cannot raise into the loop: a /joy sample that is not a
:class:`~bar.msgs.Joy`, has more than :data:`MAX_JOY_BUTTONS` buttons or axes, a button
other than 0/1 or an axis that is not a finite number is dropped whole (acting on part of
a broken sample would be guessing) and counted in :attr:`ModeManager.rejected_inputs`; it
does not count as the pad being alive. A standby state that is not a StandbyState is
dropped the same way.
"""

from __future__ import annotations

import logging
import math
import threading
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from dataclasses import dataclass

import numpy as np

from bar.control import ControllerManager, FallbackEvent, Strictness, SwitchPlan, SwitchResult
from bar.modes.joy import JoyDecoder
from bar.modes.machine import ModeChart, Outcome, soft_candidates
from bar.modes.params import ModeManagerParams
from bar.modes.spec import FALLBACK, SAFETY_FAULT, Chart, Intent
from bar.modes.velocity import VelocityCommander, resolve_ranges
from bar.msgs import ControlMode, Header, Joy, SafetyStatus, StandbyState
from bar.topics import CONTROL_MODE, CONTROLLER_STATE, JOY, mode_trigger
from bar.transport import Bus

log = logging.getLogger(__name__)

TRIGGER_TIMEOUT_S = 2.0
INTENTS = tuple(i.value for i in Intent)
MAX_JOY_BUTTONS = 64
"""More buttons or axes than this in one /joy sample: not a gamepad, dropped."""
_ARRAYS = (list, tuple, np.ndarray)
_INTS = (int, np.integer)
_REALS = (int, float, np.integer, np.floating)
_FLAGS = (bool, np.bool_, int, np.integer)


def joy_problem(msg: object) -> str:
    """Why ``msg`` is not a usable gamepad sample ("" if it is). Bounded work."""
    if not isinstance(msg, Joy):
        return f"a {type(msg).__name__}, not a Joy"
    buttons, axes = msg.buttons, msg.axes
    if not isinstance(buttons, _ARRAYS) or not isinstance(axes, _ARRAYS):
        return "buttons or axes are not arrays"
    if len(buttons) > MAX_JOY_BUTTONS or len(axes) > MAX_JOY_BUTTONS:
        return f"{len(buttons)} buttons, {len(axes)} axes (at most {MAX_JOY_BUTTONS})"
    for b in buttons:
        if not isinstance(b, _INTS) or (b != 0 and b != 1):
            return f"button value {b!r} is not 0 or 1"
    for a in axes:
        if not isinstance(a, _REALS) or not math.isfinite(a):
            return f"axis value {a!r} is not a finite number"
    return ""


@dataclass(frozen=True, slots=True)
class TriggerResult:
    """A trigger service's answer (std_srvs/Trigger)."""

    success: bool
    message: str


@dataclass(frozen=True, slots=True)
class TransitionRecord:
    """One transition the chart took: when, from, to, on which event, and why."""

    t: float
    source: str
    target: str
    event: str
    cause: str


class ModeManager:
    """Drives the statechart from operator input, safety and the controller manager."""

    def __init__(
        self,
        params: ModeManagerParams,
        chart: Chart,
        manager: ControllerManager,
        bus: Bus,
        now: Callable[[], float],
        soft_states: Sequence[str] = (),
        velocity_ranges: np.ndarray | None = None,
    ) -> None:
        self.params = params
        self.manager = manager
        self.bus = bus
        self.now = now
        self.chart = ModeChart(chart, self)
        self.soft_states = set(soft_states)
        self.joy = JoyDecoder(params.joy)
        self.velocity = VelocityCommander(
            params.joy,
            resolve_ranges(params.joy.velocity_ranges, None) if velocity_ranges is None
            else velocity_ranges, bus, now)
        """The base velocity command (:mod:`bar.modes.velocity`): zero on every transition."""
        self.transitions: list[TransitionRecord] = []
        self.refusals: list[tuple[float, str, str]] = []
        self.last_refused_intent = ""
        self.last_refusal_reason = ""
        self.quit_requested = False
        self._period = 1.0 / params.tick_rate_hz
        self._next_tick = 0.0
        self._entered_at = now()
        self._control_thread = threading.get_ident()
        self._pending: list[tuple[str, Future[TriggerResult]]] = []
        self._pending_lock = threading.Lock()
        self._standby_finished = False
        self._safety_ok = True
        self._joy_sub = bus.subscribe(JOY.name, qos=JOY.qos)
        self._standby_sub = bus.subscribe(
            params.standby_state_topic, self._on_standby_state, CONTROLLER_STATE.qos
        )
        self._mode_pub = bus.publisher(CONTROL_MODE.name, CONTROL_MODE.qos)
        self._warned_short_joy = False
        self.rejected_inputs: Counter[str] = Counter()
        """Per topic, input messages dropped as malformed (see the module docstring)."""
        self._last_joy: float | None = None
        self.joy_lost = False
        """Whether a pad that was publishing has gone quiet for ``joy.lost_timeout_s``."""
        for intent in INTENTS:
            bus.advertise(mode_trigger(intent), self._trigger_service(intent))
        self.halted = ""
        """Why the mode manager was stopped by its supervisor (empty while it runs)."""

    def _trigger_service(self, intent: str) -> Callable[[object], TriggerResult]:
        def serve(_request: object) -> TriggerResult:
            return self.trigger(intent)

        return serve

    def halt(self, reason: str) -> None:
        """Stop taking intents for good (the supervisor found this node broken)."""
        self.halted = reason
        with self._pending_lock:
            pending, self._pending = self._pending, []
        for intent, future in pending:
            future.set_result(TriggerResult(False, f"{intent} refused: mode manager stopped"))

    # ----------------------------------------------------------------- inputs
    def _reject(self, topic: str, why: str) -> None:
        self.rejected_inputs[topic] += 1
        n = self.rejected_inputs[topic]
        if n == 1 or n % 1000 == 0:
            log.warning("dropped %d malformed message(s) on %s: %s", n, topic, why)

    def _on_standby_state(self, msg: object) -> None:
        if not isinstance(msg, StandbyState) or not isinstance(msg.is_finished, _FLAGS):
            self._reject(self.params.standby_state_topic, f"a {type(msg).__name__}")
            return
        self._standby_finished = bool(msg.is_finished)

    @property
    def state(self) -> str:
        """The chart's current atomic state."""
        return self.chart.state

    def _guards(self) -> None:
        self.chart.set_guards(standby_finished=self._standby_finished, safety_ok=self._safety_ok)

    def on_safety(self, status: SafetyStatus) -> None:
        """Called every control tick with the safety monitor's status."""
        self._safety_ok = status.ok
        if not status.ok:
            self.velocity.zero()
        if status.ok or self.chart.state in self.soft_states or self.chart.is_terminated:
            return
        outcome = self._send(SAFETY_FAULT, f"safety: {status.message}")
        if not outcome.moved and self.chart.state not in self.soft_states:
            log.critical("safety fault but the chart could not leave %s (%s); going soft",
                         outcome.source, outcome.reason)
            self._force_soft(f"safety fault: {status.message}")

    def on_fallback(self, events: Sequence[FallbackEvent]) -> None:
        """Called when the controller manager fell back: mirror it in the chart."""
        for event in events:
            self._follow_manager(f"fallback: {event.failed} ({event.reason})")

    def trigger(self, intent: str) -> TriggerResult:
        """A trigger service call; thread-safe."""
        if intent not in INTENTS:
            return TriggerResult(False, f"unknown intent {intent!r}; known: {list(INTENTS)}")
        if self.halted:
            return TriggerResult(False, f"{intent} refused: mode manager stopped ({self.halted})")
        if threading.get_ident() == self._control_thread:
            return self._intent(intent, "trigger")
        future: Future[TriggerResult] = Future()
        with self._pending_lock:
            # Checked again under the lock: a halt() between the check above and this append
            # would otherwise leave the request unanswered until the timeout.
            if self.halted:
                return TriggerResult(
                    False, f"{intent} refused: mode manager stopped ({self.halted})")
            self._pending.append((intent, future))
        try:
            return future.result(timeout=TRIGGER_TIMEOUT_S)
        except TimeoutError:
            return TriggerResult(False, f"{intent}: the control loop did not answer in time")

    def tick(self, time: float) -> None:
        """Every control tick; work happens at ``tick_rate_hz``."""
        if time < self._next_tick:
            return
        self._next_tick = time + self._period
        for msg in self._joy_sub.take():
            self._on_joy(msg, time)
        self._check_joy_lost(time)
        self.velocity.take_requests(apply=self._safety_ok)
        if self._pending:
            with self._pending_lock:
                pending, self._pending = self._pending, []
            for intent, future in pending:
                future.set_result(self._intent(intent, "trigger"))
        self._publish_mode(time)
        self.velocity.publish()

    def _check_joy_lost(self, time: float) -> None:
        bindings = self.params.joy
        if self._last_joy is None or self.joy_lost:
            return
        if time - self._last_joy > bindings.lost_timeout_s:
            self.joy_lost = True
            self.joy.reset()
            self.velocity.zero()
            log.warning("gamepad lost: no /joy for %.2f s", time - self._last_joy)
            if bindings.on_lost == "damp":
                self._intent("damp", "gamepad lost")

    def _on_joy(self, msg: Joy, time: float) -> None:
        why = joy_problem(msg)
        if why:
            self._reject(JOY.name, why)
            return
        self._last_joy = time
        if self.joy_lost:
            log.warning("gamepad back")
            self.joy_lost = False
        if len(msg.buttons) <= self.joy.highest_button and not self._warned_short_joy:
            log.warning("/joy has %d buttons; bindings use index %d", len(msg.buttons),
                        self.joy.highest_button)
            self._warned_short_joy = True
        for intent in self.joy.update(msg.buttons):
            self._intent(intent, "joy")
        if self._safety_ok and not self.chart.is_terminated:
            self.velocity.on_joy(msg.axes)

    # --------------------------------------------------------------- handling
    def _intent(self, intent: str, cause: str) -> TriggerResult:
        outcome = self._send(intent, cause)
        if outcome.moved:
            return TriggerResult(True, outcome.message)
        self.last_refused_intent = intent
        self.last_refusal_reason = outcome.reason
        self.refusals.append((self.now(), intent, outcome.reason))
        log.info("%s", outcome.message)
        return TriggerResult(False, outcome.message)

    def _send(self, event: str, cause: str) -> Outcome:
        self._guards()
        outcome = self.chart.send(event)
        if outcome.moved:
            self._record(outcome, cause)
        if outcome.error:
            log.error("statechart error on %s: %s", event, outcome.error)
        if self.chart.is_terminated:
            self.quit_requested = True
        self._follow_manager(f"resync after {event}")
        return outcome

    def _record(self, outcome: Outcome, cause: str) -> None:
        t = self.now()
        self.transitions.append(TransitionRecord(t, outcome.source, outcome.target,
                                                 outcome.event, cause))
        self._entered_at = t
        self.velocity.zero()  # every state starts standing still (see bar.modes.velocity)
        # Telemetry goes out at tick_rate_hz, and at once on a transition: a remote policy
        # runner starts its episode when it sees its controller become active.
        self._publish_mode(t)
        log.info("%.3f s  %s → %s on %s (%s)", t, outcome.source, outcome.target,
                 outcome.event, cause)

    def active_mode_controllers(self) -> list[str]:
        """Active controllers that claim command interfaces."""
        m = self.manager
        return [c for c in m.active_controllers() if m.holds_commands(c)]

    # The chart's switcher (bar.modes.machine.Switcher): its validators plan, actions commit.
    def plan(self, controller: str) -> SwitchPlan:
        """A plan making ``controller`` the only mode controller (STRICT); no side effects."""
        active = self.active_mode_controllers()
        if active == [controller]:
            return self.manager.plan_switch(strictness=Strictness.STRICT)  # nothing to do
        return self.manager.plan_switch(
            activate=[controller],
            deactivate=[c for c in active if c != controller],
            strictness=Strictness.STRICT,
        )

    def commit(self, plan: SwitchPlan) -> SwitchResult:
        """Carry out a plan :meth:`plan` made."""
        return self.manager.commit(plan)

    def active(self) -> list[str]:
        """The active mode controllers (the chart follows them after a failed commit)."""
        return self.active_mode_controllers()

    def _follow_manager(self, cause: str) -> None:
        """Send ``fallback`` until the chart names the active controller."""
        for _ in range(len(self.chart.chart.states) + 1):
            active = self.active_mode_controllers()
            if self.chart.is_terminated or active == [self.chart.controller]:
                return
            if self.chart.why_not(FALLBACK):
                break
            outcome = self.chart.send(FALLBACK)
            if not outcome.moved:
                break
            self._record(outcome, cause)
        active = self.active_mode_controllers()
        if self.chart.is_terminated or active == [self.chart.controller]:
            return
        log.critical("chart in %s (controller %s) but the active controllers are %s",
                     self.chart.state, self.chart.controller, active)

    def _force_soft(self, cause: str) -> None:
        """Last resort: the manager goes soft (as the loop's containment does), then follow."""
        # Only controllers of soft states: the kind decides, whatever the chart binds there.
        candidates = soft_candidates(self.chart.chart)
        if self.soft_states:  # known (the stack passes them): never a stiff candidate
            soft = {self.chart.chart.controller_of(s) for s in self.soft_states}
            candidates = tuple(c for c in candidates if c in soft)
        self.manager.go_soft(cause, candidates)
        self._follow_manager(cause)

    # -------------------------------------------------------------- telemetry
    def control_mode(self, time: float) -> ControlMode:
        """The current telemetry message."""
        active = self.active_mode_controllers()
        return ControlMode(
            Header(time),
            self.chart.state,
            active[0] if active else "",
            time - self._entered_at,
            self.last_refused_intent,
            self.last_refusal_reason,
        )

    def _publish_mode(self, time: float) -> None:
        if self._mode_pub.has_subscribers:
            self._mode_pub.publish(self.control_mode(time))
