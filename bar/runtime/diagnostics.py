"""``/diagnostics``: how the loop and the hardware are doing, like ROS diagnostic_msgs.

``bar run`` publishes a :class:`DiagnosticArray` once a second: a ``loop`` status (rate,
jitter, overruns; WARN when overruns grew since the last one) and a ``hardware`` status
(the backend's counters; ERROR while a motor is faulted). The stack's Zenoh bridge adds
its own array alongside each (same stamp), with one ``transport`` status (:func:`transport_status`):
what was sent and received per topic, and what was rejected per topic and reason (WARN once
anything was).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

from bar.msgs import Header

DIAGNOSTICS_TOPIC = "/diagnostics"


class Level(IntEnum):
    """diagnostic_msgs/DiagnosticStatus levels."""

    OK = 0
    WARN = 1
    ERROR = 2


@dataclass(slots=True)
class DiagnosticStatus:
    """One component's state: level, a one-line message, named values."""

    name: str
    level: Level = Level.OK
    message: str = ""
    values: dict[str, float] = field(default_factory=dict)


@dataclass(slots=True)
class DiagnosticArray:
    """Every component's status at one time."""

    header: Header = field(default_factory=Header)
    status: list[DiagnosticStatus] = field(default_factory=list)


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
