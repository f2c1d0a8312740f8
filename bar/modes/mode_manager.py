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
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from dataclasses import dataclass

from bar.config.mode_manager import ModeManagerParams
from bar.control import ControllerManager, FallbackEvent, Strictness, SwitchPlan, SwitchResult
from bar.modes.joy import JoyDecoder
from bar.modes.machine import ModeChart, Outcome, soft_candidates
from bar.modes.spec import FALLBACK, SAFETY_FAULT, Chart, Intent
from bar.msgs import ControlMode, Header, Joy, SafetyStatus, StandbyState
from bar.transport import Bus, latched, reliable

log = logging.getLogger(__name__)

JOY_TOPIC = "/joy"
CONTROL_MODE_TOPIC = "/control_mode"
TRIGGER_PREFIX = "/bar/mode/"
TRIGGER_TIMEOUT_S = 2.0
INTENTS = tuple(i.value for i in Intent)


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
    ) -> None:
        self.params = params
        self.manager = manager
        self.bus = bus
        self.now = now
        self.chart = ModeChart(chart, self)
        self.soft_states = set(soft_states)
        self.joy = JoyDecoder(params.joy)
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
        self._joy_sub = bus.subscribe(JOY_TOPIC, qos=reliable(10))
        self._standby_sub = bus.subscribe(
            params.standby_state_topic, self._on_standby_state, latched()
        )
        self._mode_pub = bus.publisher(CONTROL_MODE_TOPIC, reliable(1))
        self._warned_short_joy = False
        self._last_joy: float | None = None
        self.joy_lost = False
        """Whether a pad that was publishing has gone quiet for ``joy.lost_timeout_s``."""
        for intent in INTENTS:
            bus.advertise(TRIGGER_PREFIX + intent, self._trigger_service(intent))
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
    def _on_standby_state(self, msg: StandbyState) -> None:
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
        if self._pending:
            with self._pending_lock:
                pending, self._pending = self._pending, []
            for intent, future in pending:
                future.set_result(self._intent(intent, "trigger"))
        self._publish_mode(time)

    def _check_joy_lost(self, time: float) -> None:
        bindings = self.params.joy
        if self._last_joy is None or self.joy_lost:
            return
        if time - self._last_joy > bindings.lost_timeout_s:
            self.joy_lost = True
            self.joy.reset()
            log.warning("gamepad lost: no /joy for %.2f s", time - self._last_joy)
            if bindings.on_lost == "damp":
                self._intent("damp", "gamepad lost")

    def _on_joy(self, msg: Joy, time: float) -> None:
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
        self.manager.go_soft(cause, soft_candidates(self.chart.chart))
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
