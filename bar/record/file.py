"""The MCAP file of a recording: encodes bar messages (CDR, JSON, protobuf) and writes them.

:class:`RecordingFile` owns the mcap ``Writer``, the CDR encoders, the tf frames and the
scene; it is handed bar messages (and the bodies' world poses) with their stack time, and
does all the encoding. It runs wherever the recorder's writer runs: in the control thread
(``bar sim``'s inline way), in a writer thread, or in the writer process
(:mod:`bar.record.writer_process`, ``bar run``'s and ``bar sim``'s way).

A write that fails (the disk is full) raises nothing: the file stops, remembers why in
:attr:`RecordingFile.error`, and closes its stream. :meth:`finish` leaves a readable file.
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path
from typing import IO, Any

import numpy as np
from mcap.writer import Writer

from bar.msgs import Imu
from bar.record.cdr_fast import Ros2Encoders
from bar.record.frames import BodyFrames
from bar.record.reader import TIME_METADATA
from bar.record.ros2_msgdefs import MSGDEFS
from bar.record.ros2_types import (
    TF_TYPE,
    CdrEncoders,
    Ros2TypesUnavailable,
    stamp_ns,
)
from bar.record.scene import INSTALL_HINT as SCENE_HINT
from bar.record.scene import SceneUnavailable, scene_schema, scene_update
from bar.record.schemas import SCHEMA_OF, SCHEMAS, dumps, to_json
from bar.topics import SCENE, TF, TF_STATIC

ROS2_NOTE = ("ROS 2 typed channels (JointState, Imu, /tf, ...) need the ros2 extra: "
             "pip install 'bar[ros2]'; this recording has bar's JSON channels only")


def extras_available() -> tuple[bool, bool]:
    """(CDR, scene): whether mcap-ros2-support and foxglove-sdk import here.

    Asked in the recording process, so a writer process records what the command would
    have recorded itself.
    """
    cdr = scene = True
    try:
        from mcap_ros2._dynamic import serialize_dynamic  # noqa: F401
    except ImportError:
        cdr = False
    try:
        import foxglove.messages  # noqa: F401
    except ImportError:
        scene = False
    return cdr, scene


class RecordingFile:
    """One recording's MCAP writer: bar messages in, encoded channels out.

    ``cdr``/``scene`` False leave those out even when the extras import (the recording
    process said they do not); ``model`` is the MuJoCo model (None on hardware): its bodies
    are the tf frames and its geoms the scene, stamped ``scene_t`` (stack seconds).
    ``fast_cdr`` False encodes every ROS 2 message with mcap-ros2-support's generic encoder
    instead of :mod:`bar.record.cdr_fast`'s (the same bytes, slower: for comparisons).
    """

    def __init__(self, stream: IO[bytes], path: str | Path, epoch_ns: int,
                 metadata: dict[str, str], model: Any = None, scene_t: float = 0.0,
                 cdr: bool = True, scene: bool = True, fast_cdr: bool = True) -> None:
        self.path = Path(path)
        self.epoch_ns = epoch_ns
        self.error = ""
        """Why the recording could not be written; '' while all is well."""
        self.notes: list[str] = []
        """What this recording lacks and why (an extra not installed)."""
        self.messages = 0
        self.counts: dict[str, int] = {}
        """Messages written per topic."""
        self._stream = stream
        self._channels: dict[str, int] = {}
        self._schema_ids: dict[str, int] = {}
        self._cdr: Ros2Encoders | None = None
        if cdr:
            with contextlib.suppress(Ros2TypesUnavailable):
                self._cdr = Ros2Encoders(CdrEncoders(), fast=fast_cdr)
        if self._cdr is None:
            self.notes.append(ROS2_NOTE)
        self.frames = BodyFrames(model) if model is not None else None
        self._pairs: dict[str, list[tuple[str, str]]] = {}
        self._closed = False
        self._writer = Writer(stream)
        try:
            self._writer.start(profile="", library="bar")
            self._writer.add_metadata(TIME_METADATA, {"epoch_ns": str(epoch_ns), **metadata})
            if model is not None:
                self._write_scene(model, scene_t, scene)
        except OSError as exc:
            self._failed(exc)

    @property
    def typed(self) -> bool:
        """Whether ROS 2 typed channels (and so /tf) are written."""
        return self._cdr is not None

    def _write_scene(self, model: Any, t: float, wanted: bool) -> None:
        ns = stamp_ns(t, self.epoch_ns)
        try:
            if not wanted:
                raise SceneUnavailable(f"the 3D scene needs foxglove-sdk: {SCENE_HINT}")
            update = scene_update(model, ns)
            schema = scene_schema()
        except SceneUnavailable as exc:
            self.notes.append(f"{exc}; this recording has no 3D scene ({SCENE.name})")
            return
        name, encoding, data = schema
        self._add(SCENE.name, ns, self._channel(SCENE.name, name, encoding, data, encoding),
                  update.encode())

    # ------------------------------------------------------------------ writing
    def message(self, topic: str, t: float, msg: Any, imu_tf: bool = False) -> None:
        """Write bar message ``msg`` logged at stack time ``t``: its ROS 2 type when it has
        one (and the ros2 extra is there), else bar's JSON. ``imu_tf``: also a /tf of the
        IMU frame (hardware without a model)."""
        if self._closed:
            return
        ns = stamp_ns(t, self.epoch_ns)
        try:
            if self._cdr is not None:
                typed = self._cdr.message(msg, self.epoch_ns)
                if typed is not None:
                    self._typed(topic, ns, *typed)
                    if imu_tf and isinstance(msg, Imu):
                        self._typed(TF.name, ns, TF_TYPE,
                                    self._cdr.imu_transform(msg, self.epoch_ns))
                    return
            schema = SCHEMA_OF.get(type(msg))
            if schema is not None:
                channel = self._channel(topic, schema, "jsonschema",
                                        json.dumps(SCHEMAS[schema]).encode(), "json")
                self._add(topic, ns, channel, dumps(to_json(msg, self.epoch_ns)))
        except OSError as exc:  # never into the control loop: stop recording, say so later
            self._failed(exc)

    def bodies(self, topic: str, t: float, xpos: np.ndarray, xquat: np.ndarray) -> None:
        """Write /tf (the moving bodies) or /tf_static (the fixed ones) from the world poses
        ``xpos``/``xquat`` (MuJoCo's ``data.xpos``/``data.xquat``) at stack time ``t``."""
        frames = self.frames
        if self._closed or frames is None or self._cdr is None:
            return
        bodies = frames.fixed if topic == TF_STATIC.name else frames.moving
        if not bodies:
            return
        ns = stamp_ns(t, self.epoch_ns)
        pairs = self._pairs.get(topic)
        if pairs is None:
            pairs = self._pairs[topic] = frames.pairs(bodies)
        try:
            self._typed(topic, ns, TF_TYPE, self._cdr.transforms(
                pairs, ns, *frames.relative((xpos, xquat), bodies)))
        except OSError as exc:
            self._failed(exc)

    def _typed(self, topic: str, ns: int, ros_type: str, data: bytes) -> None:
        channel = self._channel(topic, ros_type, "ros2msg", MSGDEFS[ros_type].encode(), "cdr")
        self._add(topic, ns, channel, data)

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

    def _add(self, topic: str, ns: int, channel: int, data: bytes) -> None:
        self._writer.add_message(channel, log_time=ns, data=data, publish_time=ns)
        self.messages += 1
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def _failed(self, exc: OSError) -> None:
        self.error = f"cannot write the recording {self.path}: {exc.strerror or exc}"
        self._closed = True
        with contextlib.suppress(OSError):
            self._stream.close()

    def finish(self) -> None:
        """Finish the file (summary, index) and close it; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
            self._stream.close()
        except OSError as exc:
            self._failed(exc)
