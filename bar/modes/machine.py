"""Build the python-statemachine chart from a :class:`~bar.modes.spec.Chart` and run it.

Switching is plan, then commit. Every transition that is not a fallback mirror carries the
validator ``request_switch``: it asks the controller manager for a *plan* of the switch to
the target state's controller (no side effects) and raises :class:`SwitchRefused` if the
plan is refused, which blocks the transition — the chart stays where the robot really is.
The running chart (:class:`ModeChart`) also gives those transitions the action
``commit_switch``, which carries the plan out. A commit can still fail (a controller's
``on_activate`` errs); the chart then follows the robot: it goes, by one of the hidden
``bar.follow.<state>`` edges only the running chart has, to the state whose controller is
really active (the manager rolled back: where it came from), and the event is reported
refused. Fallback mirrors carry neither: the manager has already switched. Every
top-level state handles ``error.execution`` by going to the chart's ``error_state`` after
logging the exception, so no callback error is ever dropped silently.
"""

from __future__ import annotations

import copy
import logging
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from statemachine import StateChart
from statemachine.io import create_machine_class_from_definition

from bar.control import Strictness, SwitchPlan, SwitchResult
from bar.errors import BarError
from bar.modes.spec import GUARDS, Chart, parse_guard

log = logging.getLogger(__name__)
ERROR_EVENT = "error.execution"
FOLLOW_PREFIX = "bar.follow."
"""Events of the running chart's hidden edges to each state: ``bar.follow.<state>``."""


class SwitchRefused(BarError):
    """The controller manager refused the switch a transition asked for."""


class Switcher(Protocol):
    """How the chart reaches the controller manager (the mode manager implements it)."""

    def plan(self, controller: str) -> SwitchPlan:
        """A plan making ``controller`` the only active mode controller; no side effects."""
        ...

    def commit(self, plan: SwitchPlan) -> SwitchResult:
        """Carry out a plan :meth:`plan` made."""
        ...

    def active(self) -> Sequence[str]:
        """The active mode controllers (those holding command interfaces)."""
        ...


class AcceptingSwitcher:
    """A switcher that accepts every switch and changes nothing (for exploring a chart)."""

    def plan(self, controller: str) -> SwitchPlan:
        """An accepted plan that does nothing."""
        return SwitchPlan((), (), Strictness.STRICT)

    def commit(self, plan: SwitchPlan) -> SwitchResult:
        """Success, with nothing done."""
        return SwitchResult(True)

    def active(self) -> Sequence[str]:
        """Nothing is active."""
        return ()


def soft_candidates(chart: Chart) -> tuple[str, ...]:
    """Where to go soft, preferred first: the error state's controller, then the initial's.

    What :meth:`~bar.control.ControllerManager.go_soft` is given by both the loop's
    containment and the mode manager (damping, then zero torque, on the shipped chart).
    """
    states = (chart.spec.error_state, chart.spec.initial)
    return tuple(dict.fromkeys(c for c in map(chart.controller_of, states) if c is not None))


def follow_targets(chart: Chart) -> list[str]:
    """Atomic, non-final states: where the chart can follow the robot, in file order."""
    return [s for s in chart.leaves() if not chart.states[s].spec.final]


def machine_definition(chart: Chart, running: bool = False) -> dict[str, Any]:
    """The nested-dict definition python-statemachine's class factory takes.

    ``running=True`` adds what only the running chart needs: the ``commit_switch`` action
    on every edge that asks for a switch, and the ``bar.follow.<state>`` edges from every
    non-final top-level state. Without them the transitions are the same (so
    :mod:`bar.modes.checks` and the SCXML export use the plain definition).
    """

    def state_def(sid: str, initial: bool) -> dict[str, Any]:
        st = chart.states[sid].spec
        d: dict[str, Any] = {"on": {}}
        if initial:
            d["initial"] = True
        if st.final:
            d["final"] = True
            del d["on"]
        if st.states:
            first = st.initial or next(iter(st.states))
            d["states"] = {c: state_def(c, c == first) for c in st.states}
        return d

    states = {s: state_def(s, s == chart.spec.initial) for s in chart.top_level()}

    def node(sid: str) -> dict[str, Any]:
        path = list(reversed(chart.ancestors(sid)))
        d = states[path[0]]
        for p in path[1:]:
            d = d["states"][p]
        return d

    for t in chart.spec.transitions:
        edge: dict[str, Any] = {"target": t.target}
        if t.guard:
            edge["cond"] = t.guard
        if t.kind != "fallback":
            edge["validators"] = "request_switch"
            if running:
                edge["on"] = "commit_switch"
        for src in chart.expand_sources(t):
            node(src).setdefault("on", {}).setdefault(t.event, []).append(dict(edge))
    for sid in chart.top_level():
        if not chart.states[sid].spec.final:
            error_edge = {"target": chart.spec.error_state, "before": "log_error",
                          "validators": "request_switch"}
            if running:
                error_edge["on"] = "commit_switch"
            states[sid]["on"].setdefault(ERROR_EVENT, []).append(error_edge)
            if running:
                for target in follow_targets(chart):
                    states[sid]["on"][FOLLOW_PREFIX + target] = [{"target": target}]
    return states


def build_machine_class(
    chart: Chart, graph_checks: bool = True, running: bool = False
) -> type[StateChart]:
    """A StateChart class for ``chart`` (python-statemachine 3.x).

    ``graph_checks=False`` turns off python-statemachine's own reachability and trap-state
    checks, for :mod:`bar.modes.checks`, which reports those with the offending state's line.
    ``running=True``: the class :class:`ModeChart` runs (see :func:`machine_definition`).
    """
    options = {} if graph_checks else {
        "validate_disconnected_states": False,
        "validate_trap_states": False,
        "validate_final_reachability": False,
    }
    return create_machine_class_from_definition(  # type: ignore[no-any-return]
        chart.spec.name, states=copy.deepcopy(machine_definition(chart, running)), **options
    )


class ChartModel:
    """What the machine's guards and callbacks resolve against.

    Guards are plain attributes set by the mode manager before each event. The validator
    asks ``switcher`` for a plan; the action commits it (see :class:`Switcher`).
    """

    def __init__(self, chart: Chart, switcher: Switcher) -> None:
        self._chart = chart
        self.switcher = switcher
        self.errors: list[BaseException] = []
        self.commit_failures: list[SwitchResult] = []
        """Commits that failed during the current :meth:`ModeChart.send`."""
        self._plans: dict[str, SwitchPlan] = {}
        for guard in GUARDS:
            setattr(self, guard, False)

    def guard_holds(self, guard: str) -> bool | None:
        """Whether ``guard`` (a name or ``not <name>``) holds; None if reading it raised."""
        name, expected = parse_guard(guard)
        try:
            return bool(getattr(self, name, False)) == expected
        except Exception:
            return None  # the machine's own cond raises too, and routes it to error_state

    def _guards_allow(self, event: str, source: str, target: str) -> bool:
        """Whether a chart transition ``event``: ``source`` → ``target`` has its guard hold.

        python-statemachine runs validators *before* the transition's cond, so a validator
        must check the guard itself, from the chart (the declared transitions), or a
        transition whose guard fails could report a refusal for a switch it never wanted.
        An edge the chart does not declare (``error.execution``) has no guard.
        """
        declared = [t for t in self._chart.spec.transitions
                    if t.event == event and t.target == target and t.kind != "fallback"
                    and source in self._chart.expand_sources(t)]
        return not declared or any(
            not t.guard or self.guard_holds(t.guard) is True for t in declared
        )

    def request_switch(self, event: Any = None, source: Any = None, target: Any = None) -> None:
        """Validator: plan the switch to ``target``'s controller; raise if refused.

        No side effects: the plan is kept for :meth:`commit_switch`, the transition's action.
        """
        if target is None or not self._guards_allow(str(event), source.id, target.id):
            return
        controller = self._chart.controller_of(target.id)
        if controller is None:
            return
        plan = self.switcher.plan(controller)
        if not plan.ok:
            raise SwitchRefused(plan.message)
        self._plans[target.id] = plan

    def commit_switch(self, target: Any = None) -> None:
        """Action: carry out the plan :meth:`request_switch` made for ``target``.

        A failed commit is recorded, not raised: :meth:`ModeChart.send` then moves the
        chart to where the robot really is.
        """
        plan = self._plans.pop(target.id, None) if target is not None else None
        if plan is None:
            return
        result = self.switcher.commit(plan)
        if not result.ok:
            log.error("switch to %s failed when committed: %s", target.id, result.message)
            self.commit_failures.append(result)

    def begin(self) -> None:
        """Forget plans and failures of an earlier event."""
        self._plans.clear()
        self.commit_failures.clear()

    def log_error(self, error: BaseException | None = None, source: Any = None) -> None:
        """``before`` callback of error.execution edges: never drop an error silently."""
        self.errors.append(error if error is not None else RuntimeError("unknown error"))
        log.error(
            "statechart callback failed in %s: %r; going to %s",
            getattr(source, "id", source), error, self._chart.spec.error_state,
        )


@dataclass(frozen=True, slots=True)
class Outcome:
    """What one event did to the chart."""

    event: str
    moved: bool
    source: str
    target: str
    reason: str = ""
    """Why the event was refused (empty when it moved)."""
    error: str = ""
    """A statechart callback error that sent the chart to its error state, if any."""

    @property
    def message(self) -> str:
        """A line for a human, as a trigger service answers."""
        if self.moved:
            return f"{self.event}: {self.source} → {self.target}"
        return f"{self.event} refused: {self.reason}"


class ModeChart:
    """The running chart: send events, read the current atomic state and its controller."""

    def __init__(self, chart: Chart, switcher: Switcher) -> None:
        self.chart = chart
        self.model = ChartModel(chart, switcher)
        self.machine_class = build_machine_class(chart, running=True)
        self.machine = self.machine_class(model=self.model)
        self._state = self._read_state()

    @property
    def state(self) -> str:
        """The current atomic state (cached: the machine moves only inside :meth:`send`)."""
        return self._state

    def _read_state(self) -> str:
        leaves = [s for s in self.machine.configuration_values if s in self.chart.states
                  and not self.chart.states[s].is_compound]
        return str(leaves[-1]) if leaves else str(next(iter(self.machine.configuration_values)))

    @property
    def controller(self) -> str | None:
        """The controller the current state says must be active."""
        return self.chart.controller_of(self.state)

    @property
    def is_terminated(self) -> bool:
        """Whether the chart reached its final state."""
        return bool(self.machine.is_terminated)

    def set_guards(self, **values: bool) -> None:
        """Set guard values before sending an event."""
        for name, value in values.items():
            setattr(self.model, name, bool(value))

    def why_not(self, event: str) -> str:
        """Why ``event`` cannot move the chart now, or '' if some transition is enabled."""
        if self.is_terminated:
            return "the run has ended"
        state = self.state
        candidates = self.chart.transitions_from(state, event)
        if not candidates:
            return f"no {event} transition from {state}"
        blocked: list[str] = []
        for t in candidates:
            if not t.guard:
                return ""
            holds = self.model.guard_holds(t.guard)
            if holds is None or holds:
                return ""  # None: the guard raised; the machine routes that to error_state
            name, expected = parse_guard(t.guard)
            blocked.append(GUARDS.get(name, name) if expected else f"{name} holds")
        return "; ".join(dict.fromkeys(blocked))

    def send(self, event: str) -> Outcome:
        """Send ``event``; a refused switch or a failing guard leaves the chart where it was.

        A switch that fails when committed (after its plan was accepted) leaves the chart
        where the robot is: the event is reported refused with the manager's reason.
        """
        before = self.state
        reason = self.why_not(event)
        if reason:
            return Outcome(event, False, before, before, reason)
        errors = len(self.model.errors)
        self.model.begin()
        try:
            self.machine.send(event)
        except SwitchRefused as exc:
            return Outcome(event, False, before, before, str(exc))
        finally:
            self._state = self._read_state()
        error = repr(self.model.errors[-1]) if len(self.model.errors) > errors else ""
        if self.model.commit_failures:
            failed = self.model.commit_failures[0].message
            self._follow_robot(before)
            after = self.state
            return Outcome(event, after != before, before, after, failed, error)
        after = self.state
        if after == before:
            return Outcome(event, False, before, after, error or "no change", error)
        return Outcome(event, True, before, after, "", error)

    def _follow_robot(self, before: str) -> None:
        """After a failed commit: go to the state whose controller is really active.

        Preferred: where the chart is, then where it came from, then the first such state
        in the chart. If no state names the robot's controllers (none or several active),
        the chart goes back to where it came from, as if the switch had been refused.
        A chart that reached its final state stays there: the run ends, and stopping the
        loop deactivates every controller.
        """
        active = list(self.model.switcher.active())
        if self.is_terminated:
            log.critical("the run ends although its last switch failed (active: %s)", active)
            return
        targets = follow_targets(self.chart)
        where = next((s for s in (self.state, before, *targets) if s in targets
                      and len(active) == 1 and self.chart.controller_of(s) == active[0]),
                     before)
        if where == self.state:
            return
        log.critical("the chart follows the robot to %s (active: %s)", where, active)
        try:
            self.machine.send(FOLLOW_PREFIX + where)
        finally:
            self._state = self._read_state()
