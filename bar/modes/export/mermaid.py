"""Mermaid ``stateDiagram-v2`` of a chart."""

from __future__ import annotations

import re

from bar.modes.export.common import (
    _MERMAID_PREFIX,
    Edge,
    _children,
    _controller,
    _initial_child,
    _is_compound,
    _is_final,
    _parent,
    edges,
)
from bar.modes.spec import Chart

_MERMAID_ID = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


def _mid(sid: str) -> str:
    """A Mermaid-safe state id."""
    if _MERMAID_ID.match(sid):
        return sid
    return "s_" + re.sub(r"[^A-Za-z0-9_]", "_", sid)


def _mtext(text: str) -> str:
    """Text Mermaid reads to the end of the line, without statement separators."""
    return re.sub(r"[\r\n;]+", " ", text).strip()


def to_mermaid(chart: Chart, *, errors: bool = True) -> str:
    """A Mermaid ``stateDiagram-v2`` of ``chart``.

    Compound states are nested ``state X { ... }`` blocks; each state has a description
    line naming its controller (``X : controller``); ``[*] --> initial`` and ``final -->
    [*]``; edges read ``event [guard]``, prefixed "⚠" (safety), "↩" (fallback) or "✖"
    (error.execution). Mermaid state diagrams have no per-edge styles (``linkStyle`` is a
    flowchart statement), so the prefixes are what tells the kinds apart; ``classDef``
    marks the error state and final states (only where Mermaid allows classes: not on or
    inside composite states).
    """
    all_edges = edges(chart, errors=errors)
    lines = [
        "---",
        f"title: {_mtext(chart.spec.name)}",
        "---",
        "stateDiagram-v2",
        "    %% Generated from the statechart by bar.modes.export; edit the chart, not this.",
        "    %% Edges: plain = operator intent, ⚠ = safety fault, "
        "↩ = controller-manager fallback, ✖ = callback error (error.execution).",
        "    classDef errorstate stroke:#c62828,stroke-width:3px",
        "    classDef finalstate fill:#e0e0e0",
    ]

    def block(parent: str | None, indent: str) -> None:
        initial = _initial_child(chart, parent)
        if initial is not None:
            lines.append(f"{indent}[*] --> {_mid(initial)}")
        for sid in _children(chart, parent):
            if _is_compound(chart, sid):
                lines.append(f"{indent}state {_block_name(sid)} {{")
                block(sid, indent + "    ")
                lines.append(f"{indent}}}")
                controller = _controller(chart, sid)
                if controller:
                    lines.append(f"{indent}note right of {_mid(sid)} : {_mtext(controller)}")
            else:
                if _mid(sid) != sid:
                    lines.append(f"{indent}state {_block_name(sid)}")
                lines.append(f"{indent}{_mid(sid)} : {_mtext(_controller(chart, sid) or '-')}")
            if sid == chart.spec.error_state:
                lines.append(f"{indent}{_mid(sid)} : (error state)")
            if _is_final(chart, sid):
                lines.append(f"{indent}{_mid(sid)} --> [*]")
        # Mermaid puts a state in the last composite block that mentions it, so an edge
        # goes inside a block only when both ends are children of that block.
        for e in all_edges:
            if _parent(chart, e.source) == _parent(chart, e.target) == parent is not None:
                lines.append(_mermaid_edge(e, indent))

    block(None, "    ")
    for e in all_edges:
        src_parent, dst_parent = _parent(chart, e.source), _parent(chart, e.target)
        if not (src_parent == dst_parent and src_parent is not None):
            lines.append(_mermaid_edge(e, "    "))
    classes = [
        ("errorstate", [s for s in chart.top_level()
                        if s == chart.spec.error_state and not _is_compound(chart, s)]),
        ("finalstate", [s for s in chart.top_level()
                        if _is_final(chart, s) and not _is_compound(chart, s)]),
    ]
    for name, members in classes:
        if members:
            lines.append(f"    class {','.join(_mid(s) for s in members)} {name}")
    return "\n".join(lines) + "\n"


def _block_name(sid: str) -> str:
    mid = _mid(sid)
    return mid if mid == sid else f'"{_mtext(sid)}" as {mid}'


def _mermaid_edge(e: Edge, indent: str) -> str:
    return f"{indent}{_mid(e.source)} --> {_mid(e.target)} : " \
           f"{_MERMAID_PREFIX[e.kind]}{_mtext(e.label)}"
