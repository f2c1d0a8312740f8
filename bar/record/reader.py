"""Read a bar MCAP recording back into plain data: bar's JSON channels and ROS 2 CDR ones.

A ``json`` channel is parsed; a ``cdr`` channel (``ros2msg`` schema) is decoded with
mcap-ros2-support's decoder (the ``ros2`` extra) into the same plain dicts and lists
(``name``, ``position``, … as in the ROS 2 message); a ``std_msgs/msg/String`` holding a
JSON object (``/control_mode``) is that object. Other channels (the protobuf scene) are
left out. Times are stack seconds: ``log_time`` less the ``epoch_ns`` of the file's
``bar.time`` metadata (0 in older recordings, whose log times were stack time already).
"""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Callable, Collection
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import make_reader

from bar.errors import BarError

TIME_METADATA = "bar.time"
"""The metadata record holding ``epoch_ns``: log time − epoch_ns = stack time."""
Rows = dict[str, list[tuple[float, dict[str, Any]]]]


class RecordingError(BarError):
    """A recording that cannot be read."""


def plain(value: Any) -> Any:
    """A decoded ROS 2 message (mcap-ros2-support's objects) as dicts, lists and numbers."""
    slots = getattr(type(value), "__slots__", None)
    if slots:
        return {name: plain(getattr(value, name)) for name in slots}
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, bytes | bytearray):
        return list(value)
    return value


def _cdr_decoder(schema: Any) -> Callable[[bytes], Any] | None:
    try:
        from mcap_ros2.decoder import DecoderFactory
    except ImportError:
        return None
    return DecoderFactory().decoder_for("cdr", schema)


def read_recording(path: str | Path, topics: Collection[str] | None = None) -> Rows:
    """Topic → [(stack time in s, decoded message), ...] in time order.

    ``topics``: only these are decoded (decoding CDR is pure Python: a plot that reads
    three topics need not decode /tf's every body).

    Raises :class:`RecordingError` for a file that is missing or not MCAP, and for one whose
    ROS 2 channels cannot be decoded here (the ``ros2`` extra missing).
    """
    path = Path(path)
    out: Rows = defaultdict(list)
    decoders: dict[int, Callable[[bytes], Any] | None] = {}
    try:
        with path.open("rb") as stream:
            reader = make_reader(stream)
            epoch_ns = 0
            for record in reader.iter_metadata():
                if record.name == TIME_METADATA:
                    epoch_ns = int(record.metadata.get("epoch_ns", "0"))
            wanted = list(topics) if topics is not None else None
            for schema, channel, message in reader.iter_messages(topics=wanted,
                                                                 log_time_order=True):
                t = (message.log_time - epoch_ns) / 1e9
                if channel.message_encoding == "json":
                    out[channel.topic].append((t, json.loads(message.data)))
                elif channel.message_encoding == "cdr" and schema is not None:
                    if schema.id not in decoders:
                        decoders[schema.id] = _cdr_decoder(schema)
                    decode = decoders[schema.id]
                    if decode is None:
                        raise RecordingError(
                            f"{path} has ROS 2 channels ({channel.topic}, {schema.name}); "
                            "reading them needs mcap-ros2-support: pip install 'bar[ros2]'")
                    out[channel.topic].append((t, _unwrap(schema.name,
                                                          plain(decode(message.data)))))
    except FileNotFoundError:
        raise RecordingError(f"no recording at {path}") from None
    except (McapError, OSError, ValueError, json.JSONDecodeError) as exc:
        raise RecordingError(f"{path} is not a readable MCAP recording: {exc}") from None
    return dict(out)


def _unwrap(schema_name: str, message: dict[str, Any]) -> dict[str, Any]:
    """A std_msgs/String of a JSON object → that object; anything else as it is."""
    if schema_name == "std_msgs/msg/String":
        text = message.get("data", "")
        if text.startswith("{"):
            try:
                parsed = json.loads(text)
            except json.JSONDecodeError:
                return message
            if isinstance(parsed, dict):
                return parsed
    return message
