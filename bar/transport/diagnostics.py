"""``/diagnostics`` from the transport: a bridge's counters as one diagnostic status.

``bar run`` publishes a :class:`~bar.msgs.DiagnosticArray` once a second (a ``loop`` and a
``hardware`` status, :mod:`bar.runtime.wall`). The stack's Zenoh bridge adds its own array
alongside each (same stamp), with one ``transport`` status (:func:`transport_status`):
what was sent and received per topic, and what was rejected per topic and reason (WARN once
anything was).
"""

from __future__ import annotations

from typing import Any

from bar.msgs import DiagnosticStatus, Level


def transport_status(name: str, counters: dict[str, Any]) -> DiagnosticStatus:
    """A bridge's counters (``ZenohBridge.counters()``) as one status.

    Values are ``sent/<topic>``, ``received/<topic>`` and ``rejected/<topic>/<reason>``;
    the level is WARN once any inbound sample was rejected.
    """
    values: dict[str, float] = {}
    for kind in ("sent", "received"):
        for topic, n in counters.get(kind, {}).items():
            values[f"{kind}/{topic}"] = float(n)
    parts: list[str] = []
    total = 0
    for topic, reasons in counters.get("rejected", {}).items():
        for reason, n in reasons.items():
            values[f"rejected/{topic}/{reason}"] = float(n)
            parts.append(f"{topic} {reason} {n}")
            total += n
    if not total:
        return DiagnosticStatus(name, Level.OK, "nothing rejected", values)
    return DiagnosticStatus(name, Level.WARN, f"{total} rejected: " + ", ".join(parts), values)
