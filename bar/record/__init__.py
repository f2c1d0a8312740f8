"""Recording runs to MCAP, reading them back, and plotting them."""

from bar.record.plot import PlotError, plot_recording
from bar.record.reader import RecordingError, read_recording
from bar.record.recorder import COMMANDS_TOPIC, TOPICS, McapRecorder

__all__ = [
    "COMMANDS_TOPIC",
    "TOPICS",
    "McapRecorder",
    "PlotError",
    "RecordingError",
    "plot_recording",
    "read_recording",
]
