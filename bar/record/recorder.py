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

Where the encoding runs (``writer``):

* ``"process"`` (``bar run`` and ``bar sim``): a writer process
  (:mod:`bar.record.writer_process`) owns the file and does all the encoding. The control
  thread copies joint states, IMU samples, the command table and the bodies' poses into a
  shared-memory ring (:mod:`bar.record.records`: a few microseconds, no allocation, no
  system call), and hands the rare messages (control mode, safety status, diagnostics,
  joy, cmd_vel, piano) to a feeder thread that pickles them to the process. With
  ``full="drop"`` (``bar run``) a full ring or queue drops the record and counts it
  (:attr:`McapRecorder.dropped`), never waits; with ``full="wait"`` (``bar sim``, lockstep:
  nothing waits for the simulation, and nothing is lost) the control thread waits for a
  free slot.
* ``"inline"``: encodes and writes in the control thread between steps.
* ``"thread"``: the control thread queues the messages, a writer thread in the same
  interpreter encodes and writes them (it competes with the control thread for the GIL);
  beyond :data:`QUEUE_LIMIT` queued items new ones are dropped and counted.

A write that fails (the disk is full), or a writer process that dies, never reaches the
control loop: the recorder stops recording, remembers why in :attr:`McapRecorder.error`,
and the command reports it after the run. ``close()`` always leaves a readable file unless
the writer process was killed, and is safe to call twice.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from pathlib import Path
from typing import IO, Any, Literal

import numpy as np

from bar.msgs import Header, Imu, JointState, MITCommand
from bar.record.file import ROS2_NOTE, RecordingFile, extras_available
from bar.record.frames import BodyFrames
from bar.record.reader import RecordingError
from bar.record.records import BODIES, COMMAND, HEAD, IMU_KIND, JOINTS, Layout
from bar.record.scene import INSTALL_HINT as SCENE_HINT
from bar.record.writer_process import WriterProcess, loop_cpus_to_avoid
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
RING_TOPICS = (*TOPICS, *OPTIONAL_TOPICS, TF.name, TF_STATIC.name)
"""Topic codes of the ring's rows (:class:`bar.record.records.Layout`)."""
QUEUE_LIMIT = 20_000
RING_SLOTS = 4096
"""Rows of the writer process's ring: ~10 s of bar run's records at 100 Hz."""
WAIT_POLL_S = 0.0005
"""With ``full="wait"``: how often a full ring is looked at again."""
Writer = Literal["inline", "thread", "process"]
__all__ = ["COMMANDS_TOPIC", "QUEUE_LIMIT", "RING_SLOTS", "ROS2_NOTE", "TOPICS", "McapRecorder"]

# What the inline and thread ways hand the file: ("msg", topic, t, msg, imu_tf) or
# ("bodies", topic, t, xpos, xquat).
Item = tuple[Any, ...]


class McapRecorder:
    """Taps the bus and the loop; write with :meth:`close`.

    ``writer`` says where the encoding runs (see the module's notes); ``ring_slots`` and
    ``full`` are the writer process's ring size and what a full ring does (``"drop"`` or
    ``"wait"``). ``fast_cdr`` False encodes with mcap-ros2-support's generic CDR encoder
    instead of :mod:`bar.record.cdr_fast` (the same bytes, more CPU: for comparisons).
    """

    def __init__(self, path: str | Path, loop: ControlLoop, rate_hz: float = 100.0,
                 tf_rate_hz: float | None = None, writer: Writer = "inline",
                 ring_slots: int = RING_SLOTS,
                 full: Literal["drop", "wait"] = "drop", fast_cdr: bool = True) -> None:
        if writer not in ("inline", "thread", "process"):
            raise ValueError(f"writer is inline, thread or process, not {writer!r}")
        self.path = Path(path)
        self.loop = loop
        self.writer = writer
        stack = loop.stack
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            stream: IO[bytes] = self.path.open("wb")
        except OSError as exc:
            raise RecordingError(f"cannot write the recording {self.path}: {exc}") from None
        self.error = ""
        """Why the recording could not be written; '' while all is well."""
        self.notes: list[str] = []
        """What this recording lacks and why (an extra not installed), for the command to say."""
        self.messages = 0
        self.counts: dict[str, int] = {}
        """Messages written per topic (once closed, for the writer process)."""
        self.dropped = 0
        """Records the writer was too far behind to take, never waited for."""
        self.rows = 0
        """Rows put in the writer process's ring (``writer="process"``)."""
        self.waited_s = 0.0
        """Seconds the loop waited for a free ring row (``full="wait"``): the writer's pace."""
        self.epoch_ns = time.time_ns() - round(stack.clock.now() * 1e9)
        self._closed = False
        self._stopped = False  # the writer failed: nothing more is sent
        self._every = 1.0 / rate_hz
        self._tf_every = 1.0 / (tf_rate_hz or rate_hz)  # the bodies at each recorded step
        self._next: dict[str, float] = {}
        model = getattr(stack.hardware, "model", None)
        self._data = getattr(stack.hardware, "data", None)
        if self._data is None:
            model = None
        self._names = list(stack.loaded.robot.joint_names)
        cdr, scene = extras_available()
        self._typed = cdr
        fixed = BodyFrames(model).fixed if model is not None else []
        self._bodies = model is not None  # else /tf is the IMU's frame
        self._static_due = bool(fixed) and cdr
        metadata = {"clock": type(stack.clock).__name__, "robot": stack.loaded.robot.name,
                    "stack_time": "log_time - epoch_ns (ns); header stamps likewise"}
        scene_t = stack.clock.now()
        self._file: RecordingFile | None = None
        self._process: WriterProcess | None = None
        self._queue: deque[Item] = deque()
        self._wake = threading.Event()
        self._thread: threading.Thread | None = None
        self._lock = threading.Lock()
        if writer == "process":
            if not cdr:
                self.notes.append(ROS2_NOTE)
            if model is not None and not scene:
                self.notes.append(f"the 3D scene needs foxglove-sdk: {SCENE_HINT}; this "
                                  f"recording has no 3D scene ({SCENE.name})")
            self._layout = Layout(RING_TOPICS, len(self._names),
                                  int(model.nbody) if model is not None else 0)
            self._full_wait = full == "wait"
            self._names_ids: dict[int, tuple[list[str], int]] = {}
            self._next_names_id = 0
            try:
                self._process = WriterProcess(stream, self.path, {
                    "path": str(self.path), "epoch_ns": self.epoch_ns, "metadata": metadata,
                    "model": model, "scene_t": scene_t, "cdr": cdr, "scene": scene,
                    "topics": RING_TOPICS, "joints": len(self._names),
                    "bodies": int(model.nbody) if model is not None else 0,
                    "joint_names": self._names, "avoid_cpus": loop_cpus_to_avoid(),
                    "fast_cdr": fast_cdr},
                    ring_slots, self._layout.width)
            except OSError as exc:
                raise RecordingError(f"cannot record {self.path}: {exc.strerror}") from None
            self._ring = self._process.ring
        else:
            self._file = RecordingFile(stream, self.path, self.epoch_ns, metadata, model,
                                       scene_t, cdr, scene, fast_cdr)
            self.notes += self._file.notes
            self.error = self._file.error
            if writer == "thread":
                self._thread = threading.Thread(target=self._drain_forever,
                                                name="bar-record", daemon=True)
                self._thread.start()
        stack.bus.tap(self._on_message)
        loop.after_write.append(self._on_tick)
        for topic in TOPICS:  # latched messages published before we started
            latest = stack.bus.latest(topic)
            if latest is not None:
                self._on_message(topic, latest)

    # ------------------------------------------------------------ control thread
    def _due(self, topic: str, t: float, every: float) -> bool:
        if t < self._next.get(topic, 0.0):
            return False
        self._next[topic] = t + every
        return True

    def _halted(self) -> bool:
        """Whether nothing more is recorded (closed, or the writer failed)."""
        if self._closed or self._stopped:
            return True
        process = self._process
        if process is not None and process.error:  # the writer process died or failed
            self.error = process.error
            self._stopped = True
            return True
        return False

    def _on_message(self, topic: str, msg: Any) -> None:
        if topic not in RECORDED or self._halted():
            return
        t = self.loop.stack.clock.now()
        if topic in HIGH_RATE and not self._due(topic, t, self._every):
            return
        imu_tf = (type(msg) is Imu and not self._bodies and self._typed and topic == IMU.name
                  and self._due(TF.name, t, self._tf_every))
        if self._process is None:
            self._put(("msg", topic, t, msg, imu_tf))
            return
        code = self._layout.code[topic]
        kind = type(msg)
        if kind is JointState and not msg.header.frame_id:
            names_id = self._names_id(msg.name)
            n = len(msg.name)
            if names_id >= 0 and 3 * n <= self._layout.payload and \
                    msg.position.shape == msg.velocity.shape == msg.effort.shape == (n,):
                self._row(JOINTS, code, t, msg.header.stamp, names_id, msg.position,
                          msg.velocity, msg.effort)
                return
        elif kind is Imu and not msg.header.frame_id and msg.orientation.size == 4 \
                and msg.angular_velocity.size == 3 and msg.linear_acceleration.size == 3:
            self._row(IMU_KIND, code, t, msg.header.stamp, int(imu_tf), msg.orientation,
                      msg.angular_velocity, msg.linear_acceleration)
            return
        if not self._process.send(("msg", int(code), t, msg, imu_tf)):
            self.dropped += 1

    def _names_id(self, names: list[str]) -> int:
        """The id the writer process knows ``names`` by (sent to it the first time); -1 when
        it could not be sent."""
        known = self._names_ids.get(id(names))
        if known is not None and known[0] == names:
            return known[1]
        with self._lock:  # two threads seeing new names at once get two ids
            names_id = self._next_names_id
            copy = list(names)
            assert self._process is not None
            if not self._process.send(("names", names_id, copy)):
                return -1
            self._next_names_id += 1
            self._names_ids[id(names)] = (copy, names_id)
            return names_id

    def _row(self, kind: int, code: float, t: float, stamp: float, aux: int,
             *parts: np.ndarray) -> None:
        """One ring row; dropped and counted when the ring is full (``full="drop"``)."""
        ring = self._ring
        with self._lock:  # a bus message may come from another thread than the loop's
            if self._closed:  # closed by another thread since this message came
                return
            row = ring.claim()
            if row is None:
                waiting = time.perf_counter()
                while row is None:
                    if not self._full_wait or self._halted():
                        self.dropped += 1
                        return
                    time.sleep(WAIT_POLL_S)
                    row = ring.claim()
                self.waited_s += time.perf_counter() - waiting
            row[0] = kind
            row[1] = code
            row[2] = t
            row[3] = stamp
            row[4] = aux
            at = HEAD
            for part in parts:
                n = part.size
                row[at:at + n] = part.reshape(-1)
                at += n
            ring.commit()
            self.rows += 1

    def _on_tick(self, t: float) -> None:
        if self._halted():
            return
        if t >= self._next.get(COMMANDS_TOPIC, 0.0):
            c = self.loop.stack.manager.table.commands
            if self._process is not None:
                self._next[COMMANDS_TOPIC] = t + self._every
                self._row(COMMAND, self._layout.code[COMMANDS_TOPIC], t, t, c.shape[0], c)
            else:
                self._on_message(COMMANDS_TOPIC, MITCommand(
                    Header(t), self._names, c[:, 0].copy(), c[:, 1].copy(), c[:, 2].copy(),
                    c[:, 3].copy(), c[:, 4].copy()))
        if not self._bodies or not self._typed:
            return
        data = self._data
        if self._static_due:
            self._static_due = False
            self._bodies_at(TF_STATIC.name, t, data)
        if self._due(TF.name, t, self._tf_every):
            self._bodies_at(TF.name, t, data)

    def _bodies_at(self, topic: str, t: float, data: Any) -> None:
        xpos, xquat = data.xpos, data.xquat
        if self._process is not None:
            self._row(BODIES, self._layout.code[topic], t, t, xpos.shape[0], xpos, xquat)
        else:
            self._put(("bodies", topic, t, xpos.copy(), xquat.copy()))

    # ------------------------------------------------- the inline and thread ways
    def _put(self, item: Item) -> None:
        if self._thread is None:
            self._write(item)
        elif len(self._queue) >= QUEUE_LIMIT:
            self.dropped += 1
        else:
            self._queue.append(item)
            self._wake.set()

    def _write(self, item: Item) -> None:
        file = self._file
        assert file is not None
        with self._lock:
            if item[0] == "msg":
                _, topic, t, msg, imu_tf = item
                file.message(topic, t, msg, imu_tf=imu_tf)
            else:
                _, topic, t, xpos, xquat = item
                file.bodies(topic, t, xpos, xquat)
            if file.error:
                self.error = file.error
                self._stopped = True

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

    # ------------------------------------------------------------------ close
    @property
    def backlog(self) -> int:
        """Ring rows the writer process has not taken yet (0 for the other ways, and once
        closed): how far it is behind the loop."""
        return self._ring.pending() if self._process is not None and not self._closed else 0

    @property
    def writer_pid(self) -> int | None:
        """The writer process's pid (``writer="process"``), else None."""
        return self._process.pid if self._process is not None else None

    def close(self) -> None:
        """Finish the file (summary, index) and close it; the writer process, if any, has
        ended when this returns."""
        if self._on_tick in self.loop.after_write:
            self.loop.after_write.remove(self._on_tick)
        if self._closed:
            return
        with self._lock:  # a row being written by another thread is finished first
            self._closed = True
        process = self._process
        if process is not None:
            process.close()
            result = process.result or {}
            self.messages = int(result.get("messages", 0))
            self.counts = dict(result.get("counts", {}))
            self.error = process.error
            return
        file = self._file
        assert file is not None
        if self._thread is not None:
            self._wake.set()
            self._thread.join(timeout=30.0)
            self._drain()
        file.finish()
        self.messages, self.counts = file.messages, file.counts
        self.error = file.error
