"""Recording runs to MCAP, reading them back, and plotting them.

The names below are imported on first use (PEP 562): the recording's writer process
imports :mod:`bar.record.file` without the control loop's modules.
"""

from __future__ import annotations

import importlib

TYPE_CHECKING = False
if TYPE_CHECKING:
    from typing import Any

    from bar.record.plot import PlotError, plot_recording
    from bar.record.reader import RecordingError, read_recording
    from bar.record.recorder import COMMANDS_TOPIC, TOPICS, McapRecorder

_HOME = {
    "COMMANDS_TOPIC": "bar.record.recorder",
    "TOPICS": "bar.record.recorder",
    "McapRecorder": "bar.record.recorder",
    "PlotError": "bar.record.plot",
    "plot_recording": "bar.record.plot",
    "RecordingError": "bar.record.reader",
    "read_recording": "bar.record.reader",
}

__all__ = [
    "COMMANDS_TOPIC",
    "TOPICS",
    "McapRecorder",
    "PlotError",
    "RecordingError",
    "plot_recording",
    "read_recording",
]


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module 'bar.record' has no attribute {name!r}")
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value
    return value
