"""``/diagnostics``: how the loop and the hardware are doing, like ROS diagnostic_msgs.

``bar run`` publishes a :class:`DiagnosticArray` once a second: a ``loop`` status (rate,
jitter, overruns; WARN when overruns grew since the last one) and a ``hardware`` status
(the backend's counters; ERROR while a motor is faulted).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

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
