"""Run the real machine on every reachable (state, event, guard values): the transition relation.

This is the exhaustive half of ``bar validate``'s chart check (:mod:`bar.modes.checks` reads
the relation). It drives the python-statemachine class the mode manager runs (built from
the same definition, with final states kept open, see :func:`_explorer_class`), so what it
observes is what the robot would do.

It scales linearly with the chart: the machine class is built once and one machine runs
every event. Before each event the machine is put back in the state under test by writing
that state's configuration to its model — python-statemachine keeps the active
configuration on the model (its "domain model" persistence), so this is restoring a saved
state, not replaying the path to it. Only the guards that one of the candidate transitions
names are varied; the others cannot change the outcome, and their combinations get the same
answer. So the work is at most ``states × events × 2^guards-named`` sends, never
exponential in the depth of the chart.
"""

from __future__ import annotations

import copy
import itertools
from collections import deque
from dataclasses import dataclass
from typing import Any

from statemachine import StateChart
from statemachine.io import create_machine_class_from_definition

from bar.modes.machine import AcceptingSwitcher, ChartModel, machine_definition
from bar.modes.spec import EVENTS, GUARDS, Chart, parse_guard

GuardValues = tuple[tuple[str, bool], ...]
Relation = dict[tuple[str, str, GuardValues], str]
STATE_FIELD = "state"
"""python-statemachine's default ``state_field``: where a machine keeps its configuration."""


def guard_valuations() -> list[GuardValues]:
    """Every combination of guard values, in a fixed order."""
    names = sorted(GUARDS)
    return [tuple(zip(names, values, strict=True))
            for values in itertools.product((False, True), repeat=len(names))]


@dataclass
class ExploreStats:
    """How much work :func:`explore` did (for tests and ``bench/validate.py``)."""

    machine_classes: int = 0
    """python-statemachine classes built (one per call)."""
    machines: int = 0
    """Machine instances created (one; a new one only if an event ever ended the run)."""
    sends: int = 0
    """Events sent to a machine."""
    states: int = 0
    """Atomic states explored."""


def _relevant_guards(chart: Chart, state: str, event: str) -> list[str]:
    """The guards a transition that ``event`` can take from ``state`` depends on."""
    names = {parse_guard(t.guard)[0] for t in chart.transitions_from(state, event) if t.guard}
    return sorted(n for n in names if n in GUARDS)


def _explorer_class(chart: Chart) -> type[StateChart]:
    """The mode manager's machine class, except that final states do not end the run.

    A machine that entered a final state ignores every later event for good, so each quit
    would cost a new machine (and a chart of n states n instances, each O(n) to build).
    Events are never sent *from* a final state, so where an event leads is the same; the
    definition is otherwise the one :func:`~bar.modes.machine.build_machine_class` builds.
    python-statemachine's own graph checks are off: :mod:`bar.modes.checks` reports those
    with the offending state's line.
    """

    def unfinal(states: dict[str, Any]) -> None:
        for node in states.values():
            if node.pop("final", False):
                node.setdefault("on", {})
            unfinal(node.get("states", {}))

    definition = copy.deepcopy(machine_definition(chart))
    unfinal(definition)
    return create_machine_class_from_definition(  # type: ignore[no-any-return]
        chart.spec.name, states=definition, validate_disconnected_states=False,
        validate_trap_states=False, validate_final_reachability=False,
    )


def _configuration(model: ChartModel) -> Any:
    """The active configuration python-statemachine keeps on the model (``state_field``)."""
    return getattr(model, STATE_FIELD)


def _restore(model: ChartModel, configuration: Any) -> None:
    setattr(model, STATE_FIELD, copy.copy(configuration))


def explore(chart: Chart, stats: ExploreStats | None = None) -> Relation:
    """Map every reachable (atomic state, event, guard values) to the atomic state it leads to."""
    stats = stats if stats is not None else ExploreStats()
    cls = _explorer_class(chart)
    stats.machine_classes += 1
    model = ChartModel(chart, AcceptingSwitcher())

    def new_machine() -> StateChart:
        stats.machines += 1
        return cls(model=model)

    def leaf(machine: StateChart) -> str:
        values = [v for v in machine.configuration_values if not chart.states[v].is_compound]
        return str(values[-1])

    machine = new_machine()
    start = leaf(machine)
    saved: dict[str, Any] = {start: copy.copy(_configuration(model))}
    relation: Relation = {}
    queue = deque([start])
    all_guards = sorted(GUARDS)
    while queue:
        state = queue.popleft()
        if chart.states[state].spec.final:
            continue
        stats.states += 1
        for event in EVENTS:
            relevant = _relevant_guards(chart, state, event)
            outcome: dict[tuple[bool, ...], str] = {}
            for values in itertools.product((False, True), repeat=len(relevant)):
                _restore(model, saved[state])
                if machine.is_terminated:  # a final state stops the engine for good
                    machine = new_machine()
                for name in all_guards:
                    setattr(model, name, False)
                for name, value in zip(relevant, values, strict=True):
                    setattr(model, name, value)
                machine.send(event)
                stats.sends += 1
                nxt = leaf(machine)
                outcome[values] = nxt
                if nxt not in saved:
                    saved[nxt] = copy.copy(_configuration(model))
                    queue.append(nxt)
            for guards in guard_valuations():
                given = dict(guards)
                relation[(state, event, guards)] = outcome[tuple(given[n] for n in relevant)]
    return relation
