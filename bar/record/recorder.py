"""Record a running stack to an MCAP file, on the seed's topic names, with JSON schemas.

Topics: ``/lite/joint_states``, ``/lite/joint_commands`` (the commands handed to the
hardware, as MITCommand), ``/imu/data``, ``/control_mode``, ``/safety_status``,
``/standby_controller/state``, and a simulated piano's ``/piano/key_states`` and
``/piano/goal`` (at the policy rate). High-rate topics are kept at ``rate_hz`` (default 100);
events (mode, safety, standby state) are all kept. ``close()`` always leaves a readable
file, and is safe to call twice (a Ctrl-C path and a ``finally`` may both call it).

A write that fails (the disk is full, the file is ``/dev/full``) never reaches the control
loop: the recorder stops recording, remembers why in :attr:`McapRecorder.error`, and the
command reports it after the run (``bar sim`` exits 1).
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path
from typing import IO, Any

from mcap.writer import Writer

from bar.msgs import Header, MITCommand
from bar.record.reader import RecordingError
from bar.record.schemas import SCHEMA_OF, SCHEMAS, encode
from bar.runtime.loop import ControlLoop
from bar.topics import (
    CONTROL_MODE,
    IMU,
    JOINT_COMMANDS,
    JOINT_STATES,
    PIANO_GOAL,
    PIANO_KEY_STATES,
    SAFETY_STATUS,
    STANDBY_STATE,
)

COMMANDS_TOPIC = JOINT_COMMANDS.name
HIGH_RATE = {JOINT_STATES.name, IMU.name, COMMANDS_TOPIC}
TOPICS = (JOINT_STATES.name, COMMANDS_TOPIC, IMU.name, CONTROL_MODE.name, SAFETY_STATUS.name,
          STANDBY_STATE.name)
PIANO_TOPICS = (PIANO_KEY_STATES.name, PIANO_GOAL.name)
"""Recorded too when a simulated piano publishes them (not every robot has one)."""
RECORDED = frozenset((*TOPICS, *PIANO_TOPICS))


class McapRecorder:
    """Taps the bus and the loop; write with :meth:`close`."""

    def __init__(self, path: str | Path, loop: ControlLoop, rate_hz: float = 100.0) -> None:
        self.path = Path(path)
        self.loop = loop
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._stream: IO[bytes] = self.path.open("wb")
        except OSError as exc:
            raise RecordingError(f"cannot write the recording {self.path}: {exc}") from None
        self.error = ""
        """Why the recording could not be written; '' while all is well."""
        self._closed = False
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._every = 1.0 / rate_hz
        self._next: dict[str, float] = {}
        self.messages = 0
        self._writer = Writer(self._stream)
        try:
            self._writer.start(profile="", library="bar")
            self._schemas = {
                name: self._writer.register_schema(name, "jsonschema", json.dumps(s).encode())
                for name, s in SCHEMAS.items()
            }
        except OSError as exc:
            self._failed(exc)
        stack = loop.stack
        self._names = list(stack.loaded.robot.joint_names)
        stack.bus.tap(self._on_message)
        loop.after_write.append(self._on_commands)
        for topic in TOPICS:  # latched messages published before we started
            latest = stack.bus.latest(topic)
            if latest is not None:
                self._on_message(topic, latest)

    def _channel(self, topic: str, msg: Any) -> int | None:
        channel = self._channels.get(topic)
        if channel is None:
            schema = SCHEMA_OF.get(type(msg))
            if schema is None or schema not in self._schemas:
                return None
            channel = self._writer.register_channel(topic, "json", self._schemas[schema])
            self._channels[topic] = channel
        return channel

    def _on_message(self, topic: str, msg: Any) -> None:
        if self._closed or topic not in RECORDED:
            return
        t = self.loop.stack.clock.now()
        if topic in HIGH_RATE:
            if t < self._next.get(topic, 0.0):
                return
            self._next[topic] = t + self._every
        ns = round(t * 1e9)
        try:
            channel = self._channel(topic, msg)
            if channel is None:
                return
            self._writer.add_message(channel, log_time=ns, data=encode(msg), publish_time=ns)
        except OSError as exc:  # never into the control loop: stop recording, say so later
            self._failed(exc)
            return
        self.messages += 1

    def _failed(self, exc: OSError) -> None:
        self.error = f"cannot write the recording {self.path}: {exc.strerror or exc}"
        self._closed = True
        with contextlib.suppress(OSError):
            self._stream.close()

    def _on_commands(self, t: float) -> None:
        if self._closed or t < self._next.get(COMMANDS_TOPIC, 0.0):
            return
        c = self.loop.stack.manager.table.commands
        msg = MITCommand(Header(t), self._names, c[:, 0].copy(), c[:, 1].copy(),
                         c[:, 2].copy(), c[:, 3].copy(), c[:, 4].copy())
        self._on_message(COMMANDS_TOPIC, msg)

    def close(self) -> None:
        """Finish the file (summary, index) and close it."""
        if self._on_commands in self.loop.after_write:
            self.loop.after_write.remove(self._on_commands)
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
            self._stream.close()
        except OSError as exc:
            self._failed(exc)
