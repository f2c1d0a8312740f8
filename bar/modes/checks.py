"""What ``bar validate`` proves about a statechart.

Static checks read the spec (names, structure, controllers, fallback mirrors, ambiguous
events). The exhaustive check then runs the *real* python-statemachine machine — the one
the mode manager runs — on every (state, event, guard values) triple reachable from the
initial state, and checks the safety properties on the transition relation it observed:

* every state is reachable from the initial one;
* every stiff state goes to a soft state on ``safety_fault``, whatever the guards;
* policy states are entered only from a standby state and only when standby is finished;
* the final (quit) state is reachable from every state.
"""

from __future__ import annotations

import itertools
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from statemachine import StateChart

from bar.errors import Problem
from bar.modes.machine import AcceptingSwitcher, ChartModel, build_machine_class
from bar.modes.spec import (
    ANY,
    EVENTS,
    FALLBACK,
    GUARDS,
    SAFETY_FAULT,
    Chart,
    StateSpec,
    TransitionSpec,
    parse_guard,
)

SOFT_TYPES = frozenset({"bar/ZeroTorqueController", "bar/DampingController"})
POLICY_TYPES = frozenset({"bar/RLPolicyController", "bar/RemotePolicyController"})
STANDBY_TYPES = frozenset({"bar/StandbyController"})
RESERVED_IDS = frozenset(dir(StateChart)) | set(EVENTS)

GuardValues = tuple[tuple[str, bool], ...]


@dataclass(frozen=True)
class ControllerFacts:
    """What the chart checks need to know of the robot's controllers."""

    types: Mapping[str, str]
    """Controller name → type name."""
    fallbacks: Mapping[str, list[str]]
    """Controller name → its fallback_controllers."""
    mode_controllers: frozenset[str]
    """Controllers that claim command interfaces."""


def soft_states(chart: Chart, types: Mapping[str, str]) -> set[str]:
    """Atomic states whose controller is soft (by type, or by the state's ``soft:``)."""
    out = set()
    for sid in chart.leaves():
        st = chart.states[sid].spec
        if st.soft is not None:
            if st.soft:
                out.add(sid)
        elif st.controller and types.get(st.controller) in SOFT_TYPES:
            out.add(sid)
    return out


def _leaves_of_type(chart: Chart, types: Mapping[str, str], kinds: frozenset[str]) -> set[str]:
    return {
        s for s in chart.leaves()
        if (c := chart.states[s].spec.controller) is not None and types.get(c) in kinds
    }


def check_chart(chart: Chart, facts: ControllerFacts | None) -> list[Problem]:
    """Every problem with ``chart``; with ``facts``, also against the robot's controllers."""
    problems = _check_structure(chart)
    if problems:
        return problems  # the machine cannot be built from a structurally broken chart
    if facts is not None:
        problems += _check_controllers(chart, facts)
    problems += _check_ambiguity(chart)
    try:
        relation = explore(chart)
    except Exception as exc:  # python-statemachine's own definition checks
        return [*problems, chart.problem(("statechart",), f"the chart cannot be built: {exc}")]
    types = facts.types if facts else {}
    problems += check_relation(chart, relation, types)
    return problems


def _check_structure(chart: Chart) -> list[Problem]:
    out: list[Problem] = []
    spec = chart.spec
    seen: dict[str, tuple[str | int, ...]] = {}

    def walk(states: Mapping[str, StateSpec], path: tuple[str | int, ...]) -> None:
        for sid, st in states.items():
            here = (*path, sid)
            if sid in seen:
                out.append(chart.problem(here, f"state id {sid!r} is used twice"))
            seen[sid] = here
            walk(st.states, (*here, "states"))

    walk(spec.states, ("statechart", "states"))
    for sid, info in chart.states.items():
        st = info.spec
        if sid in RESERVED_IDS or not sid.isidentifier():
            out.append(chart.problem(info.path, f"state id {sid!r} is reserved or not an "
                                     "identifier (it may not be an event name)"))
        if st.states:
            if st.controller:
                out.append(chart.problem((*info.path, "controller"),
                                         "a compound state has no controller of its own"))
            if st.initial is not None and st.initial not in st.states:
                out.append(chart.problem((*info.path, "initial"),
                                         f"initial child {st.initial!r} is not a child of {sid}"))
            if st.final:
                out.append(chart.problem(info.path, "a final state cannot have children"))
        elif not st.final and not st.controller:
            out.append(chart.problem(info.path, f"state {sid} names no controller"))
        if st.final and info.parent is not None:
            out.append(chart.problem(info.path, "final states must be top-level"))
    if spec.initial not in spec.states:
        out.append(chart.problem(("statechart", "initial"),
                                 f"initial state {spec.initial!r} is not a top-level state"))
    err = chart.states.get(spec.error_state)
    if err is None or err.spec.final:
        out.append(chart.problem(("statechart", "error_state"),
                                 f"error_state {spec.error_state!r} is not a non-final state"))
    for i, t in enumerate(spec.transitions):
        path = chart.transition_path(i)
        if t.event not in EVENTS:
            out.append(chart.problem((*path, "event"),
                                     f"unknown event {t.event!r}; known: {list(EVENTS)}"))
        for src in t.sources:
            if src != ANY and src not in chart.states:
                out.append(chart.problem((*path, "source"), f"source state {src!r} does not exist"))
            elif src != ANY and chart.states[src].spec.final:
                out.append(chart.problem((*path, "source"), f"{src} is final: nothing leaves it"))
        if t.target not in chart.states:
            out.append(chart.problem((*path, "target"),
                                     f"target state {t.target!r} does not exist"))
        if t.guard:
            name, _ = parse_guard(t.guard)
            if name not in GUARDS:
                out.append(chart.problem((*path, "guard"),
                                         f"unknown guard {t.guard!r}; known: {list(GUARDS)}"))
    return out


def _check_controllers(chart: Chart, facts: ControllerFacts) -> list[Problem]:
    out: list[Problem] = []
    for info in chart.states.values():
        c = info.spec.controller
        if c is not None and c not in facts.types:
            out.append(chart.problem((*info.path, "controller"),
                                     f"controller {c!r} is not defined in the robot's "
                                     f"controller_manager; defined: {sorted(facts.types)}"))
    if out:
        return out
    state_of = {chart.states[s].spec.controller: s for s in chart.leaves()}
    for sid in chart.leaves():
        c = chart.states[sid].spec.controller
        if c is None or chart.states[sid].spec.final:
            continue
        wanted = [f for f in facts.fallbacks.get(c, []) if f in facts.mode_controllers]
        edges = chart.transitions_from(sid, FALLBACK)
        info = chart.states[sid]
        if wanted and not edges:
            target = state_of.get(wanted[0], "?")
            out.append(chart.problem(info.path, (
                f"{c} falls back to {wanted[0]}, but state {sid} has no fallback transition "
                f"(add {{event: fallback, source: {sid}, target: {target}, kind: fallback}})")))
        elif edges and not wanted:
            out.append(chart.problem(info.path, (
                f"state {sid} has a fallback transition, but {c} has no fallback_controllers")))
        elif edges:
            target_controller = chart.controller_of(edges[0].target)
            if target_controller != wanted[0]:
                out.append(chart.problem(info.path, (
                    f"{c} falls back to {wanted[0]}, but the fallback transition from {sid} "
                    f"goes to {edges[0].target} ({target_controller})")))
    return out


def _check_ambiguity(chart: Chart) -> list[Problem]:
    out: list[Problem] = []
    index = {id(t): i for i, t in enumerate(chart.spec.transitions)}
    reported: set[tuple[int, int]] = set()
    for sid in chart.leaves():
        for event in EVENTS:
            by_source: dict[str, list[TransitionSpec]] = {}
            for t in chart.transitions_from(sid, event):
                src = next(s for s in chart.expand_sources(t) if s in chart.ancestors(sid))
                by_source.setdefault(src, []).append(t)
            for same in by_source.values():
                for a, b in itertools.combinations(same, 2):
                    key = (index[id(a)], index[id(b)])
                    if key in reported or (a.guard and b.guard and a.guard != b.guard):
                        continue
                    reported.add(key)
                    out.append(chart.problem(chart.transition_path(key[1]), (
                        f"event {event} from {sid} matches transitions {key[0]} and {key[1]} "
                        "with no guard to tell them apart")))
    return out


# ------------------------------------------------------------------ exhaustive
def guard_valuations() -> list[GuardValues]:
    """Every combination of guard values."""
    names = sorted(GUARDS)
    return [tuple(zip(names, values, strict=True))
            for values in itertools.product((False, True), repeat=len(names))]


Relation = dict[tuple[str, str, GuardValues], str]


def explore(chart: Chart) -> Relation:
    """Run the real machine on every reachable (state, event, guards); map to the next state."""
    cls = build_machine_class(chart, graph_checks=False)  # reported below, with lines

    def fresh() -> tuple[StateChart, ChartModel]:
        model = ChartModel(chart, AcceptingSwitcher())
        return cls(model=model), model

    def leaf(machine: StateChart) -> str:
        values = [v for v in machine.configuration_values if not chart.states[v].is_compound]
        return str(values[-1])

    machine, _ = fresh()
    start = leaf(machine)
    paths: dict[str, list[tuple[str, GuardValues]]] = {start: []}
    relation: Relation = {}
    queue = deque([start])
    while queue:
        state = queue.popleft()
        if chart.states[state].spec.final:
            continue
        for event in EVENTS:
            for guards in guard_valuations():
                machine, model = fresh()
                for past_event, past_guards in paths[state]:
                    for name, value in past_guards:
                        setattr(model, name, value)
                    machine.send(past_event)
                for name, value in guards:
                    setattr(model, name, value)
                machine.send(event)
                nxt = leaf(machine)
                relation[(state, event, guards)] = nxt
                if nxt not in paths:
                    paths[nxt] = [*paths[state], (event, guards)]
                    queue.append(nxt)
    return relation


def _first_transition(chart: Chart, state: str, event: str, guards: GuardValues) -> int | None:
    values = dict(guards)
    for t in chart.transitions_from(state, event):
        if t.guard:
            name, expected = parse_guard(t.guard)
            if values.get(name) != expected:
                continue
        return chart.spec.transitions.index(t)
    return None


def check_relation(chart: Chart, relation: Relation, types: Mapping[str, str]) -> list[Problem]:
    """The safety properties of the observed transition relation."""
    out: list[Problem] = []
    reached = {chart.entry_leaf(chart.spec.initial)} | set(relation.values())
    for sid in chart.leaves():
        if sid not in reached:
            out.append(chart.problem(chart.states[sid].path,
                                     f"state {sid} is not reachable from {chart.spec.initial}"))
    soft = soft_states(chart, types) if types else set()
    finals = {s for s in chart.leaves() if chart.states[s].spec.final}
    if types:
        for sid in sorted(reached - soft - finals):
            targets = {relation[(sid, SAFETY_FAULT, g)] for g in guard_valuations()}
            if not targets <= soft:
                out.append(chart.problem(chart.states[sid].path, (
                    f"stiff state {sid} has no safety-fault edge to a soft state "
                    f"(safety_fault leads to {sorted(targets)})")))
        policy = _leaves_of_type(chart, types, POLICY_TYPES)
        standby = _leaves_of_type(chart, types, STANDBY_TYPES)
        for (src, event, guards), dst in sorted(relation.items()):
            if dst not in policy or dst == src:
                continue
            finished = dict(guards).get("standby_finished", False)
            if src in standby and finished:
                continue
            i = _first_transition(chart, src, event, guards)
            path = chart.transition_path(i) if i is not None else chart.states[dst].path
            why = "not from a standby state" if src not in standby else "without standby_finished"
            out.append(chart.problem(path, (
                f"policy state {dst} is entered from {src} on {event} {why}; policy states "
                "must be entered only from standby, guarded by standby_finished")))
    successors: dict[str, set[str]] = {}
    for (src, _, _), dst in relation.items():
        successors.setdefault(src, set()).add(dst)
    for sid in sorted(reached - finals):
        if not finals or not _reaches(sid, finals, successors):
            out.append(chart.problem(chart.states[sid].path,
                                     f"no quit (final) state is reachable from {sid}"))
    return _dedupe(out)


def _reaches(start: str, goals: Iterable[str], successors: Mapping[str, set[str]]) -> bool:
    goals = set(goals)
    seen = {start}
    queue = deque([start])
    while queue:
        s = queue.popleft()
        if s in goals:
            return True
        for nxt in successors.get(s, ()):
            if nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return False


def _dedupe(problems: list[Problem]) -> list[Problem]:
    seen: set[str] = set()
    out = []
    for p in problems:
        if str(p) not in seen:
            seen.add(str(p))
            out.append(p)
    return out
