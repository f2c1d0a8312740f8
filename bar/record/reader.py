"""Read a bar MCAP recording back into plain data."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import make_reader

from bar.errors import BarError


class RecordingError(BarError):
    """A recording that cannot be read."""


def read_recording(path: str | Path) -> dict[str, list[tuple[float, dict[str, Any]]]]:
    """Topic → [(log time in s, decoded JSON message), ...] in time order."""
    path = Path(path)
    out: dict[str, list[tuple[float, dict[str, Any]]]] = defaultdict(list)
    try:
        with path.open("rb") as stream:
            reader = make_reader(stream)
            for _schema, channel, message in reader.iter_messages(log_time_order=True):
                out[channel.topic].append((message.log_time / 1e9, json.loads(message.data)))
    except FileNotFoundError:
        raise RecordingError(f"no recording at {path}") from None
    except (McapError, OSError, ValueError, json.JSONDecodeError) as exc:
        raise RecordingError(f"{path} is not a readable MCAP recording: {exc}") from None
    return dict(out)
