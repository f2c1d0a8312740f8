"""Draw and export a :class:`~bar.modes.spec.Chart`: Mermaid, Graphviz DOT/SVG and SCXML.

These are bar's own exporters, written from the chart rather than from python-statemachine's
renderer, because that renderer cannot style single edges and bar's diagrams must tell the
kinds of edge apart:

* operator **intents** (``damp``, ``load``, ``start_*``, ``quit``): plain;
* **safety** faults: "⚠" in Mermaid, dashed red in DOT;
* controller-manager **fallbacks** mirrored in the chart: "↩" in Mermaid, dotted blue in DOT;
* **error** edges (``error.execution``), which the machine builder adds to every top-level
  non-final state so that an exception in a statechart callback goes to the chart's
  ``error_state``: "✖" in Mermaid, dashed orange in DOT.

Every state shows its controller and every guarded edge reads ``event [guard]``.

:func:`to_scxml` writes a W3C SCXML document with the same states and transitions as the
class :func:`bar.modes.machine.build_machine_class` builds (error edges included), which
python-statemachine's own loader (``statemachine.io.load(text, format="scxml")``) runs. The
controller of a state and the kind of an edge are kept as ``bar:controller`` / ``bar:kind``
attributes in their own namespace, which SCXML processors ignore. Two things of the bar
runtime have no SCXML form and are left out: the ``request_switch`` validator that asks the
controller manager before every non-fallback edge, and the ``log_error`` callback of the
error edges.

``python -m bar.modes.export --update-docs`` regenerates the diagram embedded in
``docs/statechart.md`` (and ``docs/statechart.svg`` when Graphviz is installed);
``--check`` only says whether it is stale.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Literal
from xml.sax.saxutils import escape

from bar.errors import BarError
from bar.modes.spec import Chart, load_chart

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


# --------------------------------------------------------------------------- Mermaid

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


# --------------------------------------------------------------------------- DOT

def _q(text: str) -> str:
    """A DOT double-quoted string."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _qlines(*parts: str) -> str:
    """A quoted DOT label of several centred lines."""
    return '"' + "\\n".join(p.replace("\\", "\\\\").replace('"', '\\"') for p in parts) + '"'


def _attrs(**attrs: str) -> str:
    return "[" + ", ".join(f"{k}={v}" for k, v in attrs.items()) + "]"


def _anchor(sid: str) -> str:
    return f"__anchor_{sid}"


def _cluster(sid: str) -> str:
    return f"cluster_{sid}"


def _inside(chart: Chart, sid: str, ancestor: str) -> bool:
    return sid in chart.states and ancestor in chart.ancestors(sid)


def to_dot(chart: Chart, *, errors: bool = True, legend: bool = True) -> str:
    """Graphviz DOT text for ``chart``.

    Compound states are clusters (``compound=true``); an edge to or from one attaches to an
    invisible anchor node inside it and is clipped at the cluster's border with
    ``lhead``/``ltail``. States are labelled "name\\ncontroller". Intent edges are solid
    black, safety edges dashed red, fallback edges dotted blue, error edges dashed orange;
    labels read ``event [guard]``. A small legend explains the edge styles.
    """
    out = [
        f"digraph {_q(chart.spec.name)} {{",
        "  compound=true;",
        "  rankdir=TB;",
        f"  label={_q(chart.spec.name)};",
        "  labelloc=t;",
        "  fontname=Helvetica;",
        "  fontsize=14;",
        "  nodesep=0.5;",
        "  ranksep=0.6;",
        '  node [shape=box, style="rounded,filled", fillcolor=white, fontname=Helvetica, '
        "fontsize=11];",
        "  edge [fontname=Helvetica, fontsize=10];",
    ]

    def start_marker(parent: str | None, indent: str) -> None:
        initial = _initial_child(chart, parent)
        if initial is None:
            return
        marker = "__start__" if parent is None else f"__start_{parent}"
        out.append(f'{indent}{_q(marker)} {_attrs(shape="point", width="0.15", label=_q(""))};')
        if _is_compound(chart, initial):
            out.append(f"{indent}{_q(marker)} -> {_q(_anchor(initial))} "
                       f"{_attrs(lhead=_q(_cluster(initial)))};")
        else:
            out.append(f"{indent}{_q(marker)} -> {_q(initial)};")

    def states(parent: str | None, indent: str) -> None:
        start_marker(parent, indent)
        for sid in _children(chart, parent):
            info = chart.states[sid]
            if info.is_compound:
                label = [sid] + ([info.spec.controller] if info.spec.controller else [])
                out.append(f"{indent}subgraph {_q(_cluster(sid))} {{")
                out.append(f"{indent}  label={_qlines(*label)};")
                out.append(f'{indent}  style="rounded"; color=gray40; fontsize=12;')
                out.append(f"{indent}  {_q(_anchor(sid))} "
                           f"{_attrs(shape='point', style='invis', width='0.01', label=_q(''))};")
                states(sid, indent + "  ")
                out.append(f"{indent}}}")
                continue
            label = [sid, info.spec.controller or "(no controller)"]
            extra: dict[str, str] = {}
            if sid == chart.spec.error_state:
                label.append("(error state)")
                extra["penwidth"] = "2"
            if info.spec.final:
                extra["peripheries"] = "2"
                extra["fillcolor"] = _q("#e0e0e0")
            out.append(f"{indent}{_q(sid)} {_attrs(label=_qlines(*label), **extra)};")

    states(None, "  ")
    for e in edges(chart, errors=errors):
        attrs = {k: _q(v) if k == "color" else v for k, v in _DOT_STYLE[e.kind].items()}
        tail, head = e.source, e.target
        if _is_compound(chart, e.source):
            tail = _anchor(e.source)
            if not _inside(chart, e.target, e.source):
                attrs["ltail"] = _q(_cluster(e.source))
        if _is_compound(chart, e.target):
            head = _anchor(e.target)
            if not _inside(chart, e.source, e.target):
                attrs["lhead"] = _q(_cluster(e.target))
        out.append(f"  {_q(tail)} -> {_q(head)} {_attrs(label=_q(e.label), **attrs)};")
    if legend:
        kinds = [k for k in _LEGEND if errors or k != "error"]
        out.append('  subgraph "cluster_legend" {')
        out.append('    label="legend"; style="dashed"; color=gray60; fontsize=10;')
        out.append('    node [shape=point, width=0.05, label=""];')
        for kind in kinds:
            a, b = f"__legend_{kind}_a", f"__legend_{kind}_b"
            style = {k: _q(v) if k == "color" else v for k, v in _DOT_STYLE[kind].items()}
            out.append(f"    {_q(a)} -> {_q(b)} {_attrs(label=_q(_LEGEND[kind]), **style)};")
        out.append("  }")
    out.append("}")
    return "\n".join(out) + "\n"


def to_svg(chart: Chart, *, errors: bool = True) -> str:
    """SVG of :func:`to_dot`, rendered by Graphviz's ``dot``.

    Raises :class:`GraphvizMissing` when ``dot`` is not on PATH and :class:`DiagramError`
    when it fails.
    """
    dot = shutil.which("dot")
    if dot is None:
        raise GraphvizMissing()
    try:
        proc = subprocess.run(
            [dot, "-Tsvg"], input=to_dot(chart, errors=errors).encode(),
            capture_output=True, timeout=120, check=False,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise DiagramError(f"could not run Graphviz's dot: {exc}") from None
    if proc.returncode != 0:
        raise DiagramError(
            f"Graphviz's dot failed (exit {proc.returncode}): "
            f"{proc.stderr.decode(errors='replace').strip()}"
        )
    return proc.stdout.decode()


# --------------------------------------------------------------------------- SCXML

def _xattr(text: str) -> str:
    """A double-quoted, escaped XML attribute value."""
    return '"' + escape(text, {'"': "&quot;", "\n": "&#10;", "\r": "&#13;", "\t": "&#9;"}) + '"'


def _xcomment(text: str) -> str:
    """An XML comment; ``--`` is not allowed inside one."""
    text = re.sub(r"-{2,}", lambda m: "- " * len(m.group()), text).rstrip("-")
    return f"<!-- {text} -->"


def to_scxml(chart: Chart) -> str:
    """A W3C SCXML document with the states and transitions of ``chart``'s machine.

    Compound states are nested ``<state initial=...>``, final states ``<final>``; each
    transition sits in its (expanded) source state with ``event``, ``target`` and
    ``cond`` (the guard as written). The ``error.execution`` edges of the machine builder
    are included. ``bar:controller`` and ``bar:kind`` annotate states and transitions.
    """
    by_source: dict[str, list[Edge]] = {}
    for e in edges(chart, errors=True):
        by_source.setdefault(e.source, []).append(e)
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        _xcomment(
            f"Statechart {chart.spec.name}, generated by bar.modes.export from the bar chart. "
            "bar:controller is the controller active in a state and bar:kind what an edge is "
            "for (intent, safety, fallback, error); SCXML processors ignore both. Not "
            "expressible here: the bar runtime asks the controller manager before every "
            "non-fallback edge (request_switch) and logs the error of every error.execution "
            "edge (log_error)."
        ),
        f"<scxml xmlns={_xattr(SCXML_NS)} xmlns:bar={_xattr(BAR_NS)} version=\"1.0\" "
        f"name={_xattr(chart.spec.name)} initial={_xattr(chart.spec.initial)}>",
    ]

    def state(sid: str, indent: str) -> None:
        info = chart.states[sid]
        tag = "final" if info.spec.final else "state"
        attrs = f"id={_xattr(sid)}"
        if info.is_compound:
            attrs += f" initial={_xattr(_initial_child(chart, sid) or '')}"
        if info.spec.controller:
            attrs += f" bar:controller={_xattr(info.spec.controller)}"
        own = by_source.get(sid, [])
        if not own and not info.is_compound:
            lines.append(f"{indent}<{tag} {attrs}/>")
            return
        lines.append(f"{indent}<{tag} {attrs}>")
        for e in own:
            cond = f" cond={_xattr(e.guard)}" if e.guard else ""
            lines.append(f"{indent}  <transition event={_xattr(e.event)} "
                         f"target={_xattr(e.target)}{cond} bar:kind={_xattr(e.kind)}/>")
        for child in info.spec.states:
            state(child, indent + "  ")
        lines.append(f"{indent}</{tag}>")

    for sid in chart.top_level():
        state(sid, "  ")
    lines.append("</scxml>")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- docs

def repo_root() -> Path:
    """The source tree this module lives in (``bar/modes/export.py`` → its root)."""
    return Path(__file__).resolve().parents[2]


def docs_block(mermaid: str) -> str:
    """The Markdown put between the diagram markers of docs/statechart.md."""
    return f"{DOCS_BEGIN}\n```mermaid\n{mermaid.rstrip()}\n```\n{DOCS_END}"


def embedded_mermaid(markdown: str) -> str | None:
    """The Mermaid text between the diagram markers of ``markdown``, or None."""
    m = re.search(
        re.escape(DOCS_BEGIN) + r"\s*```mermaid\n(.*?)```\s*" + re.escape(DOCS_END),
        markdown, re.S,
    )
    return m.group(1) if m else None


def _iter_outputs(root: Path) -> Iterator[tuple[Path, str]]:
    chart = load_chart(root / "statecharts" / "mode_manager.yaml")
    md = root / "docs" / "statechart.md"
    text = md.read_text(encoding="utf-8")
    if DOCS_BEGIN not in text or DOCS_END not in text:
        raise DiagramError(f"{md}: the markers {DOCS_BEGIN} and {DOCS_END} are missing")
    start = text.index(DOCS_BEGIN)
    end = text.index(DOCS_END, start) + len(DOCS_END)
    yield md, text[:start] + docs_block(to_mermaid(chart)) + text[end:]
    if shutil.which("dot") is not None:
        yield root / "docs" / "statechart.svg", to_svg(chart)


def update_docs(root: Path | None = None, *, check: bool = False) -> list[Path]:
    """Regenerate docs/statechart.md's diagram (and docs/statechart.svg if ``dot`` exists).

    Returns the files that changed (with ``check``, that would change; nothing is written).
    The SVG is not compared in ``check`` mode: its bytes depend on the Graphviz version.
    """
    root = root or repo_root()
    changed = []
    for path, content in _iter_outputs(root):
        old = path.read_text(encoding="utf-8") if path.exists() else None
        if check:
            if path.suffix == ".md" and old != content:
                changed.append(path)
            continue
        if old != content:
            path.write_text(content, encoding="utf-8")
            changed.append(path)
    return changed


def main(argv: list[str] | None = None) -> int:
    """``python -m bar.modes.export --update-docs | --check``."""
    parser = argparse.ArgumentParser(
        prog="python -m bar.modes.export",
        description="Regenerate the statechart diagram in docs/statechart.md.",
    )
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--update-docs", action="store_true", help="rewrite the docs diagram")
    group.add_argument("--check", action="store_true", help="exit 1 if the docs are stale")
    args = parser.parse_args(argv)
    try:
        changed = update_docs(check=args.check)
    except (BarError, OSError) as exc:
        print(f"bar.modes.export: error: {exc}", file=sys.stderr)
        return 1
    if args.check:
        for path in changed:
            print(f"{path} is stale; regenerate it with: {REGENERATE}")
        return 1 if changed else 0
    for path in changed:
        print(f"wrote {path}")
    if shutil.which("dot") is None:
        print("Graphviz's dot is not installed: docs/statechart.svg was not regenerated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
