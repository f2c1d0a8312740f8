"""Build the python-statemachine chart from a :class:`~bar.modes.spec.Chart` and run it.

Every transition that is not a fallback mirror carries the validator ``request_switch``: it
asks the controller manager for the switch to the target state's controller and raises
:class:`SwitchRefused` if the manager says no, which blocks the transition — the chart stays
where the robot really is. Fallback mirrors carry no validator: the manager has already
switched. Every top-level state handles ``error.execution`` by going to the chart's
``error_state`` after logging the exception, so no callback error is ever dropped silently.
"""

from __future__ import annotations

import copy
import logging
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from statemachine import StateChart
from statemachine.io import create_machine_class_from_definition

from bar.control import SwitchResult
from bar.errors import BarError
from bar.modes.spec import GUARDS, Chart, parse_guard

log = logging.getLogger(__name__)
ERROR_EVENT = "error.execution"


class SwitchRefused(BarError):
    """The controller manager refused the switch a transition asked for."""


def machine_definition(chart: Chart) -> dict[str, Any]:
    """The nested-dict definition python-statemachine's class factory takes."""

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
        for src in chart.expand_sources(t):
            node(src).setdefault("on", {}).setdefault(t.event, []).append(dict(edge))
    for sid in chart.top_level():
        if not chart.states[sid].spec.final:
            states[sid]["on"].setdefault(ERROR_EVENT, []).append(
                {"target": chart.spec.error_state, "before": "log_error",
                 "validators": "request_switch"}
            )
    return states


def build_machine_class(chart: Chart, graph_checks: bool = True) -> type[StateChart]:
    """A StateChart class for ``chart`` (python-statemachine 3.x).

    ``graph_checks=False`` turns off python-statemachine's own reachability and trap-state
    checks, for :mod:`bar.modes.checks`, which reports those with the offending state's line.
    """
    options = {} if graph_checks else {
        "validate_disconnected_states": False,
        "validate_trap_states": False,
        "validate_final_reachability": False,
    }
    return create_machine_class_from_definition(  # type: ignore[no-any-return]
        chart.spec.name, states=copy.deepcopy(machine_definition(chart)), **options
    )


class ChartModel:
    """What the machine's guards and callbacks resolve against.

    Guards are plain attributes set by the mode manager before each event. ``switch`` is
    called with the controller to activate and must return a :class:`SwitchResult`.
    """

    def __init__(self, chart: Chart, switch: Callable[[str], SwitchResult]) -> None:
        self._chart = chart
        self._switch = switch
        self.errors: list[BaseException] = []
        for guard in GUARDS:
            setattr(self, guard, False)

    def guard_holds(self, guard: str) -> bool | None:
        """Whether ``guard`` (a name or ``not <name>``) holds; None if reading it raised."""
        name, expected = parse_guard(guard)
        try:
            return bool(getattr(self, name, False)) == expected
        except Exception:
            return None  # the machine's own cond raises too, and routes it to error_state

    def request_switch(self, target: Any, transition: Any = None) -> None:
        """Validator: ask for the switch; raise :class:`SwitchRefused` if refused.

        python-statemachine runs validators *before* the transition's cond, so the guard is
        checked here first: a transition whose guard does not hold must not switch anything.
        """
        conds = getattr(transition, "cond", None) or ()
        for cond in conds:
            holds = self.guard_holds(str(cond.func))
            if holds is None or holds != bool(cond.expected_value):
                return
        controller = self._chart.controller_of(target.id)
        if controller is None:
            return
        result = self._switch(controller)
        if not result.ok:
            raise SwitchRefused(result.message)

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

    def __init__(self, chart: Chart, switch: Callable[[str], SwitchResult]) -> None:
        self.chart = chart
        self.model = ChartModel(chart, switch)
        self.machine_class = build_machine_class(chart)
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
        """Send ``event``; a refused switch or a failing guard leaves the chart where it was."""
        before = self.state
        reason = self.why_not(event)
        if reason:
            return Outcome(event, False, before, before, reason)
        errors = len(self.model.errors)
        try:
            self.machine.send(event)
        except SwitchRefused as exc:
            return Outcome(event, False, before, before, str(exc))
        finally:
            self._state = self._read_state()
        after = self.state
        error = repr(self.model.errors[-1]) if len(self.model.errors) > errors else ""
        if after == before:
            return Outcome(event, False, before, after, error or "no change", error)
        return Outcome(event, True, before, after, "", error)
