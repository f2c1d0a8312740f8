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

from bar.modes.export.common import (
    BAR_NS,
    DOCS_BEGIN,
    DOCS_END,
    ERROR_EVENT,
    GRAPHVIZ_MISSING,
    REGENERATE,
    SCXML_NS,
    DiagramError,
    Edge,
    EdgeKind,
    GraphvizMissing,
    edges,
)
from bar.modes.export.docs import docs_block, embedded_mermaid, main, repo_root, update_docs
from bar.modes.export.dot import to_dot, to_svg
from bar.modes.export.mermaid import to_mermaid
from bar.modes.export.scxml import to_scxml

__all__ = [
    "BAR_NS",
    "DOCS_BEGIN",
    "DOCS_END",
    "ERROR_EVENT",
    "GRAPHVIZ_MISSING",
    "REGENERATE",
    "SCXML_NS",
    "DiagramError",
    "Edge",
    "EdgeKind",
    "GraphvizMissing",
    "docs_block",
    "edges",
    "embedded_mermaid",
    "main",
    "repo_root",
    "to_dot",
    "to_mermaid",
    "to_scxml",
    "to_svg",
    "update_docs",
]
