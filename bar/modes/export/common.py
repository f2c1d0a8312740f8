"""The drawn edges and what every format shares: edge kinds, their looks, errors."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from bar.errors import BarError
from bar.modes.spec import Chart

ERROR_EVENT = "error.execution"
"""The event python-statemachine raises when a callback fails (see bar.modes.machine)."""

EdgeKind = Literal["intent", "safety", "fallback", "error"]

SCXML_NS = "http://www.w3.org/2005/07/scxml"
BAR_NS = "https://bar.dev/scxml"

DOCS_BEGIN = "<!-- diagram:begin -->"
DOCS_END = "<!-- diagram:end -->"
REGENERATE = "python -m bar.modes.export --update-docs"
"""The command that regenerates the diagram in docs/statechart.md."""

GRAPHVIZ_MISSING = (
    "svg needs Graphviz's `dot` program, which is not installed "
    "(Debian/Ubuntu: apt-get install graphviz; macOS: brew install graphviz); "
    "mermaid and dot formats work without it"
)

_MERMAID_PREFIX: dict[str, str] = {
    "intent": "", "safety": "⚠ ", "fallback": "↩ ", "error": "✖ ",
}
_DOT_STYLE: dict[str, dict[str, str]] = {
    "intent": {"color": "black", "fontcolor": "black", "style": "solid"},
    "safety": {"color": "red", "fontcolor": "red", "style": "dashed", "penwidth": "1.5"},
    "fallback": {"color": "blue", "fontcolor": "blue", "style": "dotted", "penwidth": "1.5"},
    "error": {"color": "darkorange", "fontcolor": "darkorange", "style": "dashed",
              "arrowhead": "empty"},
}
_LEGEND: dict[str, str] = {
    "intent": "operator intent",
    "safety": "safety fault",
    "fallback": "controller-manager fallback",
    "error": "callback error (error.execution)",
}


class DiagramError(BarError):
    """A diagram could not be produced."""


class GraphvizMissing(DiagramError):
    """SVG was asked for but Graphviz's ``dot`` program is not installed."""

    def __init__(self, message: str = GRAPHVIZ_MISSING) -> None:
        super().__init__(message)


@dataclass(frozen=True, slots=True)
class Edge:
    """One drawn transition: a chart transition with one source, or an error edge."""

    source: str
    target: str
    event: str
    guard: str | None
    kind: EdgeKind

    @property
    def label(self) -> str:
        """``event [guard]``, or ``event`` when unguarded."""
        return f"{self.event} [{self.guard}]" if self.guard else self.event


def edges(chart: Chart, *, errors: bool = True) -> list[Edge]:
    """Every transition of ``chart`` with its sources expanded, in file order.

    With ``errors`` (the default), the ``error.execution`` edges the machine builder adds
    from every top-level non-final state to ``error_state`` come last, as in the machine.
    """
    out = [
        Edge(src, t.target, t.event, t.guard, t.kind)
        for t in chart.spec.transitions
        for src in chart.expand_sources(t)
    ]
    if errors:
        out += [
            Edge(sid, chart.spec.error_state, ERROR_EVENT, None, "error")
            for sid in chart.top_level()
            if not chart.states[sid].spec.final
        ]
    return out


def _children(chart: Chart, sid: str | None) -> list[str]:
    if sid is None:
        return chart.top_level()
    return list(chart.states[sid].spec.states)


def _initial_child(chart: Chart, sid: str | None) -> str | None:
    if sid is None:
        return chart.spec.initial
    st = chart.states[sid].spec
    return st.initial or next(iter(st.states), None)


def _is_compound(chart: Chart, sid: str) -> bool:
    info = chart.states.get(sid)
    return bool(info and info.is_compound)


def _parent(chart: Chart, sid: str) -> str | None:
    info = chart.states.get(sid)
    return info.parent if info else None


def _controller(chart: Chart, sid: str) -> str | None:
    info = chart.states.get(sid)
    return info.spec.controller if info else None


def _is_final(chart: Chart, sid: str) -> bool:
    info = chart.states.get(sid)
    return bool(info and info.spec.final)
