"""Which states of a chart can be stiff, and the checks that keep stiffness attended.

Soft and stiff are what each controller's class declares
(:class:`~bar.control.ControllerKind`), read through the registry into a mapping of
controller name → kind; a controller missing from it is stiff (unknown means dangerous). A
state's ``soft: false`` makes a soft controller count as stiff; ``soft: true`` on a stiff
controller is an error, never a way to make it soft.
"""

from __future__ import annotations

from collections.abc import Mapping

from bar.control import ControllerKind
from bar.errors import Problem
from bar.modes.spec import Chart, Intent, parse_guard

DAMP = Intent.DAMP.value
LOAD = Intent.LOAD.value
SAFETY_GUARD = "safety_ok"


def kind_of(kinds: Mapping[str, ControllerKind], controller: str | None) -> ControllerKind:
    """The kind of ``controller`` (STIFF if unknown; SOFT for no controller at all)."""
    if controller is None:
        return ControllerKind.SOFT  # a final state with no controller: the run has ended
    return kinds.get(controller, ControllerKind.STIFF)


def soft_states(chart: Chart, kinds: Mapping[str, ControllerKind]) -> set[str]:
    """Atomic states whose controller declares itself soft (and whose ``soft:`` agrees)."""
    out = set()
    for sid in chart.leaves():
        st = chart.states[sid].spec
        if st.soft is False:
            continue  # the chart may be more careful than the controller, never less
        if kind_of(kinds, st.controller).is_soft:
            out.add(sid)
    return out


def stiff_states(chart: Chart, kinds: Mapping[str, ControllerKind]) -> set[str]:
    """Atomic states that can command stiffness.

    Stiff, policy and standby controllers, controllers of unknown kind, and ``soft: false``.
    """
    return {
        sid for sid in chart.leaves()
        if chart.states[sid].spec.soft is False
        or kind_of(kinds, chart.states[sid].spec.controller).is_stiff
    }


def leaves_of_kind(
    chart: Chart, kinds: Mapping[str, ControllerKind], kind: ControllerKind
) -> set[str]:
    """Atomic states whose controller declares ``kind``."""
    return {
        s for s in chart.leaves()
        if (c := chart.states[s].spec.controller) is not None and kinds.get(c) is kind
    }


def check_load_guards(chart: Chart) -> list[Problem]:
    """LOAD makes the robot stiff: it must be guarded by ``safety_ok``, not negated."""
    out: list[Problem] = []
    for i, t in enumerate(chart.spec.transitions):
        if t.event != LOAD:
            continue
        path = chart.transition_path(i)
        if t.guard is None:
            out.append(chart.problem(path, (
                f"a load transition needs guard: {SAFETY_GUARD} (load makes the robot stiff; "
                "it must be refused while the safety monitor reports a fault)")))
        elif parse_guard(t.guard) != (SAFETY_GUARD, True):
            out.append(chart.problem((*path, "guard"), (
                f"a load transition must be guarded by {SAFETY_GUARD}, not {t.guard!r} "
                "(load makes the robot stiff)")))
    return out


def check_unattended_states(chart: Chart, kinds: Mapping[str, ControllerKind]) -> list[Problem]:
    """Initial, error and final states are soft; no damp edge targets a stiff state."""
    out: list[Problem] = []
    stiff = stiff_states(chart, kinds)
    spec = chart.spec

    def stiff_why(sid: str) -> str | None:
        leaf = chart.entry_leaf(sid)
        st = chart.states[leaf].spec
        if leaf not in stiff:
            return None
        if st.soft is False:
            return f"state {leaf} says soft: false"
        kind = kind_of(kinds, st.controller)
        return f"{st.controller} is a {kind.value} controller (it can command stiffness)"

    for key, sid, role in (("initial", spec.initial, "the initial state (the robot starts "
                                                     "there)"),
                           ("error_state", spec.error_state, "the error state (where any "
                                                             "callback failure sends the chart)")):
        why = stiff_why(sid)
        if why:
            out.append(chart.problem(("statechart", key),
                                     f"{key} {sid} is bound to a stiff controller: {why}; "
                                     f"{role} must be soft"))
    for sid in chart.leaves():
        info = chart.states[sid]
        if info.spec.final and (why := stiff_why(sid)):
            out.append(chart.problem((*info.path, "controller"),
                                     f"final state {sid} is bound to a stiff controller: {why}; "
                                     "the robot stays in it when the run ends"))
        st = info.spec
        if st.soft is True and st.controller is not None and kind_of(kinds, st.controller).is_stiff:
            out.append(chart.problem((*info.path, "soft"), (
                f"soft: true, but {st.controller} is a {kind_of(kinds, st.controller).value} "
                "controller; a chart cannot make a stiff controller soft")))
    for i, t in enumerate(spec.transitions):
        if t.event == DAMP and t.target in chart.states and (why := stiff_why(t.target)):
            out.append(chart.problem((*chart.transition_path(i), "target"),
                                     f"damp targets {t.target}, which is stiff: {why}; "
                                     "damp must go to a soft state"))
    return out


def damp_edges_to_stiff(chart: Chart, kinds: Mapping[str, ControllerKind]) -> set[int]:
    """ids of damp transitions whose target is stiff (reported at the edge itself)."""
    stiff = stiff_states(chart, kinds)
    return {id(t) for t in chart.spec.transitions
            if t.event == DAMP and t.target in chart.states and chart.entry_leaf(t.target) in stiff}
