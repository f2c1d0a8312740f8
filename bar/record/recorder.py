"""Record a running stack to one MCAP file: ROS 2 types where a standard one exists, bar's
JSON for the rest, the robot's tf frames and its 3D scene.

===========================  ==========================================  ===============
topic                        written as                                  when
===========================  ==========================================  ===============
/lite/joint_states           sensor_msgs/msg/JointState (ros2msg, cdr)   ≤ ``rate_hz``
/imu/data                    sensor_msgs/msg/Imu                         ≤ ``rate_hz``
/control_mode                std_msgs/msg/String (the bridge's JSON)     every message
/joy                         sensor_msgs/msg/Joy                         every message
/cmd_vel, /velocity_command  geometry_msgs/msg/Twist                     ≤ ``rate_hz``
/diagnostics                 diagnostic_msgs/msg/DiagnosticArray         every message
/piano/key_states, …/goal    sensor_msgs/msg/JointState                  every message
/tf                          tf2_msgs/msg/TFMessage: every moving body   ≤ ``tf_rate_hz``
                                                                         (default: rate_hz)
/tf_static                   tf2_msgs/msg/TFMessage: every fixed body    once
/robot_scene                 foxglove.SceneUpdate (protobuf)             once, at start
/lite/joint_commands         bar_msgs/MITCommand (jsonschema, json)      ≤ ``rate_hz``
/safety_status               bar_msgs/SafetyStatus (json)                every message
/standby_controller/state    bar_msgs/StandbyState (json)                every message
===========================  ==========================================  ===============

Without the ``ros2`` extra (mcap-ros2-support) the standard-typed topics are written as bar's
JSON channels instead (``bar_msgs/JointState``, ``…/Imu``, ``…/ControlMode``; no /tf), and
:attr:`McapRecorder.notes` says so; without the ``live`` extra (foxglove-sdk) there is no
scene. On hardware without a MuJoCo model, /tf carries the IMU frame (its attitude).

Time: every log, publish and header time is on the real epoch — :attr:`McapRecorder.epoch_ns`
(the wall time at which the stack's clock read 0) plus stack time. The offset is in the
file's metadata record ``bar.time`` (``epoch_ns``), so a reader recovers stack (simulated)
time as ``log_time - epoch_ns``; :func:`bar.record.read_recording` does.

Threads: ``bar sim`` writes in the control thread between steps (``background=False``: a
lockstep simulation waits for nothing else, and no message is lost). ``bar run`` passes
``background=True``: the control thread only takes copies (a dict of the message, the
bodies' poses), and a writer thread encodes and writes them; when it falls behind by
:data:`QUEUE_LIMIT` items, new ones are dropped and counted (:attr:`McapRecorder.dropped`),
never waited for.

A write that fails (the disk is full) never reaches the control loop: the recorder stops
recording, remembers why in :attr:`McapRecorder.error`, and the command reports it after
the run. ``close()`` always leaves a readable file, and is safe to call twice.
"""

from __future__ import annotations

import contextlib
import json
import threading
import time
from collections import deque
from pathlib import Path
from typing import IO, Any

from mcap.writer import Writer

from bar.msgs import Header, Imu, MITCommand
from bar.record.frames import BodyFrames
from bar.record.reader import TIME_METADATA, RecordingError
from bar.record.ros2_msgdefs import MSGDEFS
from bar.record.ros2_types import (
    TF_TYPE,
    CdrEncoders,
    Ros2TypesUnavailable,
    imu_transform,
    ros2_message,
    stamp_ns,
)
from bar.record.scene import SceneUnavailable, scene_schema, scene_update
from bar.record.schemas import SCHEMA_OF, SCHEMAS, dumps, to_json
from bar.runtime.loop import ControlLoop
from bar.topics import (
    CMD_VEL,
    CONTROL_MODE,
    DIAGNOSTICS,
    IMU,
    JOINT_COMMANDS,
    JOINT_STATES,
    JOY,
    PIANO_GOAL,
    PIANO_KEY_STATES,
    ROS_JOINT_STATES,
    SAFETY_STATUS,
    SCENE,
    STANDBY_STATE,
    TF,
    TF_STATIC,
    VELOCITY_COMMAND,
)

COMMANDS_TOPIC = JOINT_COMMANDS.name
HIGH_RATE = frozenset({JOINT_STATES.name, ROS_JOINT_STATES.name, IMU.name, COMMANDS_TOPIC,
                       CMD_VEL.name, VELOCITY_COMMAND.name})
TOPICS = (JOINT_STATES.name, COMMANDS_TOPIC, IMU.name, CONTROL_MODE.name, SAFETY_STATUS.name,
          STANDBY_STATE.name)
"""The stack's own topics, recorded on every robot."""
OPTIONAL_TOPICS = (PIANO_KEY_STATES.name, PIANO_GOAL.name, JOY.name, CMD_VEL.name,
                   VELOCITY_COMMAND.name, DIAGNOSTICS.name, ROS_JOINT_STATES.name)
"""Recorded too when something publishes them (a simulated piano, a gamepad, ``bar run``'s
diagnostics, a broadcaster on /joint_states)."""
RECORDED = frozenset((*TOPICS, *OPTIONAL_TOPICS))
QUEUE_LIMIT = 20_000
ROS2_NOTE = ("ROS 2 typed channels (JointState, Imu, /tf, ...) need the ros2 extra: "
             "pip install 'bar[ros2]'; this recording has bar's JSON channels only")

# What the writer is handed: (topic, log time ns, kind, payload).
CDR, JSON, TFS, RAW = "cdr", "json", "tf", "raw"
Item = tuple[str, int, str, Any]


class McapRecorder:
    """Taps the bus and the loop; write with :meth:`close`."""

    def __init__(self, path: str | Path, loop: ControlLoop, rate_hz: float = 100.0,
                 tf_rate_hz: float | None = None, background: bool = False) -> None:
        self.path = Path(path)
        self.loop = loop
        stack = loop.stack
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._stream: IO[bytes] = self.path.open("wb")
        except OSError as exc:
            raise RecordingError(f"cannot write the recording {self.path}: {exc}") from None
        self.error = ""
        """Why the recording could not be written; '' while all is well."""
        self.notes: list[str] = []
        """What this recording lacks and why (an extra not installed), for the command to say."""
        self.messages = 0
        self.counts: dict[str, int] = {}
        """Messages written per topic."""
        self.dropped = 0
        """Items the writer thread was too far behind to take (``background`` only)."""
        self.epoch_ns = time.time_ns() - round(stack.clock.now() * 1e9)
        self._closed = False
        self._lock = threading.Lock()
        self._every = 1.0 / rate_hz
        self._tf_every = 1.0 / (tf_rate_hz or rate_hz)  # the bodies at each recorded step
        self._next: dict[str, float] = {}
        self._channels: dict[str, int] = {}
        self._schema_ids: dict[str, int] = {}
        self._cdr: CdrEncoders | None = None
        try:
            self._cdr = CdrEncoders()
        except Ros2TypesUnavailable:
            self.notes.append(ROS2_NOTE)
        model = getattr(stack.hardware, "model", None)
        self._data = getattr(stack.hardware, "data", None)
        self._frames = BodyFrames(model) if model is not None and self._data is not None \
            else None
        self._static_due = self._frames is not None and bool(self._frames.fixed)
        self._names = list(stack.loaded.robot.joint_names)
        self._queue: deque[Item] = deque()
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        self._writer = Writer(self._stream)
        try:
            self._writer.start(profile="", library="bar")
            self._writer.add_metadata(TIME_METADATA, {
                "epoch_ns": str(self.epoch_ns), "clock": type(stack.clock).__name__,
                "robot": stack.loaded.robot.name,
                "stack_time": "log_time - epoch_ns (ns); header stamps likewise"})
            self._write_scene(model)
        except OSError as exc:
            self._failed(exc)
        if background:
            self._thread = threading.Thread(target=self._drain_forever, name="bar-record",
                                            daemon=True)
            self._thread.start()
        stack.bus.tap(self._on_message)
        loop.after_write.append(self._on_tick)
        for topic in TOPICS:  # latched messages published before we started
            latest = stack.bus.latest(topic)
            if latest is not None:
                self._on_message(topic, latest)

    # ---------------------------------------------------------------- the scene
    def _write_scene(self, model: Any) -> None:
        if model is None:
            return
        try:
            update = scene_update(model, self.epoch_ns + round(self.loop.stack.clock.now()
                                                               * 1e9))
            schema = scene_schema()
        except SceneUnavailable as exc:
            self.notes.append(f"{exc}; this recording has no 3D scene ({SCENE.name})")
            return
        self._write((SCENE.name, self.epoch_ns + round(self.loop.stack.clock.now() * 1e9),
                     RAW, (schema, update.encode())))

    # ------------------------------------------------------------ control thread
    def _due(self, topic: str, t: float, every: float) -> bool:
        if t < self._next.get(topic, 0.0):
            return False
        self._next[topic] = t + every
        return True

    def _put(self, item: Item) -> None:
        if self._thread is None:
            self._write(item)
        elif len(self._queue) >= QUEUE_LIMIT:
            self.dropped += 1
        else:
            self._queue.append(item)
            self._wake.set()

    def _on_message(self, topic: str, msg: Any) -> None:
        if self._closed or topic not in RECORDED:
            return
        t = self.loop.stack.clock.now()
        if topic in HIGH_RATE and not self._due(topic, t, self._every):
            return
        ns = stamp_ns(t, self.epoch_ns)
        if self._cdr is not None:
            typed = ros2_message(msg, self.epoch_ns)
            if typed is not None:
                self._put((topic, ns, CDR, typed))
                if isinstance(msg, Imu) and self._frames is None and topic == IMU.name \
                        and self._due(TF.name, t, self._tf_every):
                    self._put((TF.name, ns, CDR, (TF_TYPE, {
                        "transforms": [imu_transform(msg, self.epoch_ns)]})))
                return
        schema = SCHEMA_OF.get(type(msg))
        if schema is not None:
            self._put((topic, ns, JSON, (schema, to_json(msg, self.epoch_ns))))

    def _on_tick(self, t: float) -> None:
        if self._closed:
            return
        if t >= self._next.get(COMMANDS_TOPIC, 0.0):
            c = self.loop.stack.manager.table.commands
            self._on_message(COMMANDS_TOPIC, MITCommand(
                Header(t), self._names, c[:, 0].copy(), c[:, 1].copy(), c[:, 2].copy(),
                c[:, 3].copy(), c[:, 4].copy()))
        frames = self._frames
        if frames is None or self._cdr is None:
            return
        ns = stamp_ns(t, self.epoch_ns)
        if self._static_due:
            self._static_due = False
            self._put((TF_STATIC.name, ns, TFS, (frames.fixed, frames.snapshot(self._data))))
        if frames.moving and self._due(TF.name, t, self._tf_every):
            self._put((TF.name, ns, TFS, (frames.moving, frames.snapshot(self._data))))

    # ------------------------------------------------------------------ writing
    def _channel(self, topic: str, schema_name: str, schema_encoding: str, data: bytes,
                 message_encoding: str) -> int:
        channel = self._channels.get(topic)
        if channel is None:
            schema = self._schema_ids.get(schema_name)
            if schema is None:
                schema = self._writer.register_schema(schema_name, schema_encoding, data)
                self._schema_ids[schema_name] = schema
            channel = self._writer.register_channel(topic, message_encoding, schema)
            self._channels[topic] = channel
        return channel

    def _write(self, item: Item) -> None:
        topic, ns, kind, payload = item
        with self._lock:
            if self.error:
                return
            try:
                if kind == JSON:
                    schema_name, message = payload
                    channel = self._channel(topic, schema_name, "jsonschema",
                                            json.dumps(SCHEMAS[schema_name]).encode(), "json")
                    data = dumps(message)
                elif kind == RAW:
                    (schema_name, encoding, schema_data), data = payload
                    channel = self._channel(topic, schema_name, encoding, schema_data,
                                            encoding)
                else:
                    assert self._cdr is not None
                    if kind == TFS:
                        assert self._frames is not None
                        bodies, poses = payload
                        ros_type, message = TF_TYPE, self._frames.transforms(poses, bodies, ns)
                    else:
                        ros_type, message = payload
                    channel = self._channel(topic, ros_type, "ros2msg",
                                            MSGDEFS[ros_type].encode(), "cdr")
                    data = self._cdr.encode(ros_type, message)
                self._writer.add_message(channel, log_time=ns, data=data, publish_time=ns)
            except OSError as exc:  # never into the control loop: stop recording, say so later
                self._failed(exc)
                return
            self.messages += 1
            self.counts[topic] = self.counts.get(topic, 0) + 1

    def _drain(self, yielding: bool = False) -> None:
        while self._queue:
            self._write(self._queue.popleft())
            if yielding:  # hand the GIL back between items: the control thread waits less
                time.sleep(0)

    def _drain_forever(self) -> None:
        while not self._closed:
            self._wake.wait(0.1)
            self._wake.clear()
            self._drain(yielding=True)

    def _failed(self, exc: OSError) -> None:
        self.error = f"cannot write the recording {self.path}: {exc.strerror or exc}"
        self._closed = True
        with contextlib.suppress(OSError):
            self._stream.close()

    def close(self) -> None:
        """Finish the file (summary, index) and close it."""
        if self._on_tick in self.loop.after_write:
            self.loop.after_write.remove(self._on_tick)
        if self._closed:
            return
        self._closed = True
        if self._thread is not None:
            self._wake.set()
            self._thread.join(timeout=30.0)
            self._drain()
        if self.error:
            return
        try:
            self._writer.finish()
            self._stream.close()
        except OSError as exc:
            self._failed(exc)
