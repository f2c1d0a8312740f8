"""``bar sim --live`` / ``bar run --live``: the run's channels served to Foxglove, live.

A Foxglove WebSocket server (foxglove-sdk) on loopback by default (``127.0.0.1:8765``;
Foxglove's "Open connection" → ``ws://localhost:8765``). The channels are the recording's
JSON channels (:mod:`bar.record.schemas`: ``bar_msgs/*`` JSON schemas), on the same topic
names: /lite/joint_states, /imu/data, /control_mode, /safety_status,
/standby_controller/state. Log times are on the real epoch, as in ROS 2 recordings.

The control loop never waits on it: the bus callbacks only keep the newest message per
topic (every ControlMode, SafetyStatus and StandbyState in a bounded queue); a thread of
its own encodes and hands them to the server at most ``rate_hz`` times a second, and only
while a client is subscribed.
"""

from __future__ import annotations

import json
import threading
import time
from collections import deque
from typing import Any

from bar.errors import BarError
from bar.record.schemas import SCHEMA_OF, SCHEMAS, encode
from bar.runtime.loop import ControlLoop
from bar.topics import CONTROL_MODE, IMU, JOINT_STATES, SAFETY_STATUS, STANDBY_STATE

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
LATEST_ONLY = (JOINT_STATES.name, IMU.name)
EVENTS = (CONTROL_MODE.name, SAFETY_STATUS.name, STANDBY_STATE.name)
INSTALL_HINT = "pip install 'bar[live]'"


class LiveUnavailable(BarError):
    """foxglove-sdk is missing, or the server cannot listen where asked."""


class LiveServer:
    """The Foxglove server of one loop; ``open()`` it, ``close()`` it."""

    def __init__(self, loop: ControlLoop, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
                 rate_hz: float = 50.0) -> None:
        self.loop = loop
        self.host = host
        self.port = port
        self.period = 1.0 / rate_hz
        self.sent = 0
        self.epoch_ns = 0
        self._latest: dict[str, Any] = {}
        self._events: deque[tuple[str, Any, float]] = deque(maxlen=512)
        self._channels: dict[str, Any] = {}
        self._server: Any = None
        self._context: Any = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._closed = False

    def open(self) -> LiveServer:
        """Start the server and the sender thread; tap the bus."""
        try:
            import foxglove
        except ImportError:
            raise LiveUnavailable(f"--live needs foxglove-sdk: {INSTALL_HINT}") from None
        stack = self.loop.stack
        self.epoch_ns = time.time_ns() - round(stack.clock.now() * 1e9)
        # Kept: channels and server are bound through the context, which must outlive them.
        context = self._context = foxglove.Context()
        for topic in (*LATEST_ONLY, *EVENTS):
            schema_name = _schema_for(topic)
            self._channels[topic] = foxglove.Channel(
                topic, message_encoding="json", context=context,
                schema=foxglove.Schema(name=schema_name, encoding="jsonschema",
                                       data=json.dumps(SCHEMAS[schema_name]).encode()))
        try:
            self._server = foxglove.start_server(name=f"bar {stack.loaded.robot.name}",
                                                 host=self.host, port=self.port,
                                                 context=context)
        except Exception as exc:  # the port in use, a bad address
            raise LiveUnavailable(f"the Foxglove server cannot listen on {self.host}:"
                                  f"{self.port}: {exc}") from None
        self.port = int(self._server.port)
        stack.bus.tap(self._on_message)
        self._thread = threading.Thread(target=self._send, name="bar-live", daemon=True)
        self._thread.start()
        return self

    @property
    def url(self) -> str:
        """Where Foxglove connects."""
        return f"ws://{self.host}:{self.port}"

    def _on_message(self, topic: str, msg: Any) -> None:  # control thread: store only
        if self._closed:
            return
        if topic in LATEST_ONLY:
            self._latest[topic] = (msg, self.loop.stack.clock.now())
        elif topic in EVENTS:
            self._events.append((topic, msg, self.loop.stack.clock.now()))

    def _send(self) -> None:
        sent: dict[str, Any] = {}
        while not self._stop.wait(self.period):
            for topic in LATEST_ONLY:
                item = self._latest.get(topic)
                if item is not None and item is not sent.get(topic):
                    sent[topic] = item
                    self._log(topic, *item)
            while self._events:
                self._log(*self._events.popleft())

    def _log(self, topic: str, msg: Any, t: float) -> None:
        channel = self._channels[topic]
        if type(msg) not in SCHEMA_OF or not channel.has_sinks():
            return
        channel.log(encode(msg), log_time=self.epoch_ns + round(t * 1e9))
        self.sent += 1

    def close(self) -> None:
        """Stop the sender and the server (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self._server is not None:
            self._server.stop()
            self._server = None


def _schema_for(topic: str) -> str:
    known = (JOINT_STATES, IMU, CONTROL_MODE, SAFETY_STATUS, STANDBY_STATE)
    return {t.name: f"bar_msgs/{t.type}" for t in known}[topic]
