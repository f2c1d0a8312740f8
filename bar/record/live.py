"""``bar sim --live`` / ``bar run --live``: the recording's channels served to Foxglove, live.

A Foxglove WebSocket server (foxglove-sdk) on loopback by default (``127.0.0.1:8765``;
Foxglove's "Open connection" → ``ws://localhost:8765``). The channels are those
``--record`` writes (:mod:`bar.record.recorder`), on the same topic names and in the same
encodings: with the ``ros2`` extra, /lite/joint_states (sensor_msgs/msg/JointState),
/imu/data (sensor_msgs/msg/Imu), /control_mode (std_msgs/msg/String) as ``ros2msg`` schemas
with ``cdr`` messages, /tf and /tf_static (tf2_msgs/msg/TFMessage) of a MuJoCo model, and
/robot_scene (foxglove.SceneUpdate, protobuf); /safety_status and /standby_controller/state
as bar's JSON. Without the ``ros2`` extra the first three are bar's JSON channels and there
is no /tf. Log times are on the real epoch, as in recordings.

Foxglove's server keeps no message for a late client, so /robot_scene and /tf_static —
each sent once — are sent again whenever a client subscribes to them.

The control loop never waits on it: the bus callbacks only keep the newest message per
topic (every ControlMode, SafetyStatus and StandbyState in a bounded queue), the tick hook
copies the bodies' poses at most ``rate_hz`` times a second; a thread of its own encodes
and hands them to the server at most ``rate_hz`` times a second, and only while a client is
subscribed.
"""

from __future__ import annotations

import json
import threading
import time
from collections import deque
from typing import Any

from bar.errors import BarError
from bar.msgs import ControlMode, Imu, JointState
from bar.record.cdr_fast import Ros2Encoders
from bar.record.frames import BodyFrames
from bar.record.ros2_msgdefs import MSGDEFS
from bar.record.ros2_types import (
    ROS2_TYPE_OF,
    TF_TYPE,
    CdrEncoders,
    Ros2TypesUnavailable,
)
from bar.record.scene import SceneUnavailable, scene_schema, scene_update
from bar.record.schemas import SCHEMA_OF, SCHEMAS, encode
from bar.runtime.loop import ControlLoop
from bar.topics import (
    CONTROL_MODE,
    IMU,
    JOINT_STATES,
    SAFETY_STATUS,
    SCENE,
    STANDBY_STATE,
    TF,
    TF_STATIC,
)

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
LATEST_ONLY = (JOINT_STATES.name, IMU.name)
EVENTS = (CONTROL_MODE.name, SAFETY_STATUS.name, STANDBY_STATE.name)
MSG_TYPE = {t.name: t.type for t in (JOINT_STATES, IMU, CONTROL_MODE, SAFETY_STATUS,
                                     STANDBY_STATE)}
ROS2_TOPICS = {JOINT_STATES.name: ROS2_TYPE_OF[JointState], IMU.name: ROS2_TYPE_OF[Imu],
               CONTROL_MODE.name: ROS2_TYPE_OF[ControlMode]}
"""The served topics that have a standard ROS 2 type (topic → ROS 2 type)."""
INSTALL_HINT = "pip install 'bar[live]'"


class LiveUnavailable(BarError):
    """foxglove-sdk is missing, or the server cannot listen where asked."""


class _Resend:
    """Which once-only channels a client subscribed to since they were last sent."""

    def __init__(self, wanted: set[str]) -> None:
        self.wanted = wanted
        self.pending: set[str] = set()

    def on_subscribe(self, client: Any, channel: Any) -> None:
        if channel.topic in self.wanted:
            self.pending.add(channel.topic)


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
        self.notes: list[str] = []
        """What the live view lacks and why (an extra not installed)."""
        self._latest: dict[str, Any] = {}
        self._events: deque[tuple[str, Any, float]] = deque(maxlen=512)
        self._channels: dict[str, Any] = {}
        self._cdr: Ros2Encoders | None = None
        self._frames: BodyFrames | None = None
        self._data: Any = None
        self._poses: tuple[Any, float] | None = None
        self._static: tuple[Any, float] | None = None
        self._next_pose = 0.0
        self._once: dict[str, bytes] = {}
        self._resend = _Resend({SCENE.name, TF_STATIC.name})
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
        try:
            self._cdr = Ros2Encoders(CdrEncoders())
        except Ros2TypesUnavailable as exc:
            self.notes.append(f"{exc}; served as bar's JSON channels")
        # Kept: channels and server are bound through the context, which must outlive them.
        context = self._context = foxglove.Context()

        def channel(topic: str, name: str, encoding: str, data: bytes, message: str) -> None:
            self._channels[topic] = foxglove.Channel(
                topic, message_encoding=message, context=context,
                schema=foxglove.Schema(name=name, encoding=encoding, data=data))

        for topic in (*LATEST_ONLY, *EVENTS):
            ros_type = ROS2_TOPICS.get(topic)
            if self._cdr is not None and ros_type is not None:
                channel(topic, ros_type, "ros2msg", MSGDEFS[ros_type].encode(), "cdr")
            else:
                name = f"bar_msgs/{MSG_TYPE[topic]}"
                channel(topic, name, "jsonschema", json.dumps(SCHEMAS[name]).encode(), "json")
        model = getattr(stack.hardware, "model", None)
        self._data = getattr(stack.hardware, "data", None)
        if model is not None and self._data is not None:
            self._frames = BodyFrames(model)
            if self._cdr is not None:
                for topic in (TF.name, TF_STATIC.name):
                    channel(topic, TF_TYPE, "ros2msg", MSGDEFS[TF_TYPE].encode(), "cdr")
            try:
                self._once[SCENE.name] = scene_update(model, self.epoch_ns).encode()
                channel(SCENE.name, *scene_schema(), "protobuf")
            except SceneUnavailable as exc:  # foxglove-sdk is here, so only if that changes
                self.notes.append(str(exc))
        from foxglove.websocket import ServerListener

        resend = self._resend

        class Listener(ServerListener):
            def on_subscribe(self, client: Any, channel: Any) -> None:
                resend.on_subscribe(client, channel)

        try:
            self._server = foxglove.start_server(name=f"bar {stack.loaded.robot.name}",
                                                 host=self.host, port=self.port,
                                                 context=context,
                                                 server_listener=Listener())
        except Exception as exc:  # the port in use, a bad address
            raise LiveUnavailable(f"the Foxglove server cannot listen on {self.host}:"
                                  f"{self.port}: {exc}") from None
        self.port = int(self._server.port)
        stack.bus.tap(self._on_message)
        if self._frames is not None and self._cdr is not None:
            self.loop.after_write.append(self._on_tick)
        self._thread = threading.Thread(target=self._send, name="bar-live", daemon=True)
        self._thread.start()
        return self

    @property
    def url(self) -> str:
        """Where Foxglove connects."""
        return f"ws://{self.host}:{self.port}"

    # ------------------------------------------------------ control thread: store only
    def _on_message(self, topic: str, msg: Any) -> None:
        if self._closed:
            return
        if topic in LATEST_ONLY:
            self._latest[topic] = (msg, self.loop.stack.clock.now())
        elif topic in EVENTS:
            self._events.append((topic, msg, self.loop.stack.clock.now()))

    def _on_tick(self, t: float) -> None:
        if t >= self._next_pose:  # two small copies; the sender encodes them if wanted
            self._next_pose = t + self.period
            self._poses = (BodyFrames.snapshot(self._data), t)
            if self._static is None:  # after a step: the poses are the model's
                self._static = self._poses

    # ------------------------------------------------------------- sender thread
    def _send(self) -> None:
        sent: dict[str, Any] = {}
        while not self._stop.wait(self.period):
            static = self._static
            if static is not None and TF_STATIC.name not in self._once:
                assert self._frames is not None and self._cdr is not None
                ns = self.epoch_ns + round(static[1] * 1e9)
                self._once[TF_STATIC.name] = self._transforms(static[0], self._frames.fixed,
                                                              ns)
                self._resend.pending.add(TF_STATIC.name)
            for topic in list(self._resend.pending):
                if topic in self._once:  # /tf_static waits for the first step
                    self._resend.pending.discard(topic)
                    self._channels[topic].log(self._once[topic], log_time=self.epoch_ns)
                    self.sent += 1
            for topic in LATEST_ONLY:
                item = self._latest.get(topic)
                if item is not None and item is not sent.get(topic):
                    sent[topic] = item
                    self._log(topic, *item)
            while self._events:
                self._log(*self._events.popleft())
            poses = self._poses
            if poses is not None and poses is not sent.get(TF.name):
                sent[TF.name] = poses
                self._log_tf(*poses)

    def _log(self, topic: str, msg: Any, t: float) -> None:
        channel = self._channels[topic]
        if not channel.has_sinks():
            return
        ns = self.epoch_ns + round(t * 1e9)
        typed = (self._cdr.message(msg, self.epoch_ns)
                 if self._cdr is not None and topic in ROS2_TOPICS else None)
        if typed is not None:
            channel.log(typed[1], log_time=ns)
        elif type(msg) in SCHEMA_OF:
            channel.log(encode(msg, self.epoch_ns), log_time=ns)
        else:
            return
        self.sent += 1

    def _log_tf(self, poses: Any, t: float) -> None:
        assert self._frames is not None and self._cdr is not None
        ns = self.epoch_ns + round(t * 1e9)
        self._channels[TF.name].log(self._transforms(poses, self._frames.moving, ns),
                                    log_time=ns)
        self.sent += 1

    def _transforms(self, poses: Any, bodies: list[int], ns: int) -> bytes:
        """The TFMessage of ``bodies`` (their poses in their parents) stamped ``ns``."""
        assert self._frames is not None and self._cdr is not None
        return self._cdr.transforms(self._frames.pairs(bodies), ns,
                                    *self._frames.relative(poses, bodies))

    def close(self) -> None:
        """Stop the sender and the server (idempotent)."""
        if self._closed:
            return
        self._closed = True
        if self._on_tick in self.loop.after_write:
            self.loop.after_write.remove(self._on_tick)
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self._server is not None:
            self._server.stop()
            self._server = None
