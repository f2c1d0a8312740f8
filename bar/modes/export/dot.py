"""Graphviz DOT of a chart, and SVG through Graphviz's ``dot`` program."""

from __future__ import annotations

import shutil
import subprocess

from bar.modes.export.common import (
    _DOT_STYLE,
    _LEGEND,
    DiagramError,
    GraphvizMissing,
    _children,
    _initial_child,
    _is_compound,
    edges,
)
from bar.modes.spec import Chart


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
