"""Simulated MIT-mode motors: the firmware of one bus (:class:`SimulatedChannel`).

In a test, each channel gets one thread with its own ``virtual`` bus
(:class:`SimulatedMotors`); ``bar run`` runs each channel in its own process instead
(:mod:`~bar.hardware.mit.sim_process`). It answers every frame
addressed to one of its motors as the firmware does: the special frames enter or exit
motor mode, set the zero, or (Damiao) clear an error; a command frame is decoded with the
motor's ranges and latched, but only applied in motor mode; every frame gets a reply in
the motor's form (6-byte Mini Cheetah, 8-byte Damiao with state and temperatures, 8-byte
CubeMars with temperature and error code). Frames for other ids are ignored, as on a real
bus.

Between frames each motor is a rotor, ``I q'' = tau − b q' − c sign(q')`` (viscous and dry
friction; dry friction only slows a motion, so a joint at rest stays at rest under less
than ``c``), integrated with semi-implicit Euler in steps of at most ``substep_s`` over the
wall time that passed,
with ``tau`` from the MIT law (:func:`bar.hardware.mit_law.mit_torque`'s operations, in the
same order, per motor in plain Python) of the latched command, clipped to the model's
torque range; a motor out of motor mode or in an error state produces no torque.

A channel has a handful of motors and answers a few frames at a time, so its state is
plain Python lists and its codec is tables (:mod:`~bar.hardware.mit.sim_codec`, the
vectorized codec's arithmetic to the bit): at this size numpy's cost per call was most of
the firmware's work.

Tests (and ``bar`` users) can make a motor fall silent (:attr:`SimulatedMotor.silent`),
overheat (:meth:`SimulatedMotor.overheat`) or report an error state
(:meth:`SimulatedMotor.set_error`).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import threading
import time
from collections.abc import Mapping, Sequence

import can
import numpy as np

from bar.control.interfaces import DAMPING, EFFORT, POSITION, STIFFNESS, VELOCITY
from bar.hardware.mit.codec import (
    DAMIAO_DISABLED,
    DAMIAO_ENABLED,
    FORMAT_CODES,
    FRAME_BYTES,
    SPECIAL_BYTES,
    ReplyFormat,
    Special,
    reply_header,
)
from bar.hardware.mit.mapping import Motor, MotorMap
from bar.hardware.mit.sim_codec import ReplyCounts, tables_for
from bar.hardware.mit.simulation_spec import SimulationSpec
from bar.hardware.mit.socket_bus import CAN_EFF_FLAG, CAN_EFF_MASK, CAN_ERR_FLAG, CAN_RTR_FLAG

log = logging.getLogger(__name__)

_FF7 = b"\xff" * 7
_NOT_STANDARD_DATA = CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_ERR_FLAG

DAMIAO_ROTOR_OVERTEMP = 0xC
DAMIAO_COMM_LOST = 0xD
CUBEMARS_OVERTEMP = 1


class SimulatedMotor:
    """One simulated motor: a handle on its row of its channel's arrays."""

    def __init__(self, channel: SimulatedChannel, row: int, motor: Motor) -> None:
        self._ch = channel
        self._row = row
        self.motor = motor
        self.silent = False
        """When True the motor neither answers nor acts on frames (unplugged, or dead)."""

    @property
    def joint(self) -> str:
        """The joint this motor drives."""
        return self.motor.joint

    @property
    def enabled(self) -> bool:
        """Whether the motor is in motor mode."""
        return bool(self._ch.enabled[self._row])

    @property
    def position(self) -> float:
        """Encoder position as the motor reports it (motor space, rad)."""
        ch = self._ch
        return float(ch.q[self._row] - ch.zero[self._row])

    @property
    def velocity(self) -> float:
        """rad/s, motor space."""
        return float(self._ch.dq[self._row])

    @property
    def torque(self) -> float:
        """The torque applied in the last step, N m."""
        return float(self._ch.tau[self._row])

    @property
    def temperature(self) -> float:
        """Rotor (motor) temperature, °C."""
        return float(self._ch.temperature[self._row])

    @property
    def error(self) -> int:
        """The error code it reports (Damiao state 8..E or CubeMars error 1..7), 0 if none."""
        return int(self._ch.error[self._row])

    @property
    def last_command(self) -> tuple[float, float, float, float, float]:
        """The latched command: position, velocity, kp, kd, torque (motor space)."""
        c = self._ch.cmd[self._row]
        return (float(c[POSITION]), float(c[VELOCITY]), float(c[STIFFNESS]),
                float(c[DAMPING]), float(c[EFFORT]))

    @property
    def zero_sets(self) -> int:
        """How many set-zero frames this motor obeyed."""
        return int(self._ch.zero_sets[self._row])

    def overheat(self, temperature_c: float) -> None:
        """Hold the motor at ``temperature_c``; at the trip temperature the firmware trips."""
        with self._ch.lock:
            self._ch.temperature[self._row] = temperature_c
            self._ch.mos_temperature[self._row] = temperature_c
            self._ch.check_trip(self._row)
            self._ch._dirty = True

    def set_error(self, code: int) -> None:
        """Report error ``code`` (Damiao state 0x8–0xE, CubeMars 1–7) and leave motor mode."""
        fmt = self.motor.model.reply_format
        if fmt is ReplyFormat.MIT6:
            raise ValueError(f"{self.motor.label}: the 6-byte Mini Cheetah form cannot "
                             "report an error state")
        if fmt is ReplyFormat.DAMIAO and not 0x8 <= code <= 0xE:
            raise ValueError(f"Damiao error states are 0x8..0xE, not 0x{code:X}")
        if fmt is ReplyFormat.CUBEMARS and not 1 <= code <= 7:
            raise ValueError(f"CubeMars error codes are 1..7, not {code}")
        with self._ch.lock:
            self._ch.error[self._row] = code
            self._ch.enabled[self._row] = False
            self._ch._dirty = True


class SimulatedChannel:
    """The motors on one CAN channel: their firmware, one batch of frames at a time.

    The state is plain Python (lists of floats, one entry per motor): a channel has a
    handful of motors and answers a few frames per batch, where numpy's cost per call
    would be most of the work. :meth:`exchange` takes raw frames (SocketCAN ids with their
    flags, data bytes) and returns raw replies, so the firmware process needs no
    ``can.Message``; :meth:`start` runs it in a thread on python-can's ``virtual`` bus.
    """

    def __init__(
        self, channel: str, motors: Sequence[Motor], initial: Sequence[float],
        spec: SimulationSpec,
    ) -> None:
        self.channel = channel
        self.spec = spec
        k = len(motors)
        self.map = MotorMap(motors)
        self.fmt = [m.model.reply_format for m in motors]
        self._fmt_codes = np.array([FORMAT_CODES[f] for f in self.fmt], dtype=np.int8)
        self._damiao = [f is ReplyFormat.DAMIAO for f in self.fmt]
        self.width = [6 if f is ReplyFormat.MIT6 else FRAME_BYTES for f in self.fmt]
        self._tables = [tables_for(self.map.ranges, i) for i in range(k)]
        self._counts = ReplyCounts()
        self._header: list[int] = [0] * k
        """Bytes 0, 6 and 7 of each motor's reply, in place in its big-endian word."""
        self._dirty = True
        """Whether a motor's state, error or temperature changed since the last reply."""
        self.ids = [m.can_id for m in motors]
        self.reply_ids = [m.reply_id for m in motors]
        self.row_of = {m.can_id: i for i, m in enumerate(motors)}
        self.q = [float(x) for x in initial]
        self.dq = [0.0] * k
        self.tau = [0.0] * k
        self.zero = [0.0] * k
        self.cmd = [[0.0] * 5 for _ in range(k)]
        """The latched command of each motor, in :mod:`bar.control.interfaces` order."""
        self.enabled = [False] * k
        self.error = [0] * k
        self.temperature = [float(spec.ambient_temperature_c)] * k
        self.mos_temperature = [float(spec.ambient_temperature_c)] * k
        self.zero_sets = [0] * k
        self.torque_limit = [float(x) for x in self.map.ranges.t_max]
        self.motors = [SimulatedMotor(self, i, m) for i, m in enumerate(motors)]
        self.frames = 0
        self.lock = threading.Lock()
        self._last = time.perf_counter()
        self._heard = [self._last] * k
        self._timeout = None if spec.can_timeout_ms is None else spec.can_timeout_ms / 1000.0
        self._stop = threading.Event()
        self._bus: can.BusABC | None = None
        self._thread: threading.Thread | None = None

    # ------------------------------------------------------------------ thread
    def start(self) -> None:
        """Open the virtual bus and start answering."""
        self._bus = can.Bus(interface="virtual", channel=self.channel)
        self._last = time.perf_counter()
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name=f"sim-motors-{self.channel}",
                                        daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread and close the bus."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self._bus is not None:
            self._bus.shutdown()
            self._bus = None

    def _run(self) -> None:
        _ordinary_thread()
        bus = self._bus
        assert bus is not None
        while not self._stop.is_set():
            try:
                msg = bus.recv(timeout=0.05)
            except can.CanError:
                break
            batch: list[tuple[int, bytes]] = []
            while msg is not None:
                batch.append((raw_id(msg), bytes(msg.data)))
                msg = bus.recv(timeout=0.0)
            for reply_id, data in self.exchange(batch, time.perf_counter()):
                try:
                    bus.send(can.Message(arbitration_id=reply_id, data=data,
                                         is_extended_id=False))
                except can.CanError:
                    log.warning("simulated motors on %s: could not send a reply", self.channel)

    def exchange(self, frames: Sequence[tuple[int, bytes]], now: float
                 ) -> list[tuple[int, bytes]]:
        """One batch: note what was heard, integrate to ``now``, act on ``frames``.

        ``frames`` are (SocketCAN id with its EFF/RTR/ERR flags, data); the replies are
        (arbitration id, data) in the order the frames came.
        """
        with self.lock:
            self.hear(frames, now)
            self.advance(now)
            return self.handle(frames) if frames else []

    # ----------------------------------------------------------------- physics
    def advance(self, now: float) -> None:
        """Integrate from the last step to ``now`` (wall clock) under the latched commands.

        Each motor is ``I q'' = tau - b q' - c sign(q')`` by semi-implicit Euler, the same
        double-precision operations in the same order as the MIT law of
        :func:`bar.hardware.mit_law.mit_torque`, per motor in plain Python.
        """
        dt = min(now - self._last, 0.05)
        self._last = now
        if self._timeout is not None:
            self._watchdog(now)
        if dt <= 0.0:
            return
        steps = max(1, math.ceil(dt / self.spec.substep_s))
        h = dt / steps
        inertia, friction = self.spec.inertia, self.spec.friction
        gain = h / inertia
        stick = self.spec.coulomb_friction * h / inertia  # velocity dry friction removes
        neg_friction = -friction
        q, dq, tau, lim = self.q, self.dq, self.tau, self.torque_limit
        enabled, error = self.enabled, self.error
        for row, c in enumerate(self.cmd):
            if enabled[row] and not error[row]:
                p_ref, v_ref, t_ff, kp, kd = c[POSITION], c[VELOCITY], c[EFFORT], \
                    c[STIFFNESS], c[DAMPING]
            else:  # out of motor mode, or in an error state: no torque
                p_ref = v_ref = t_ff = kp = kd = 0.0
            x, v, t_max = q[row], dq[row], lim[row]
            torque = 0.0
            for _ in range(steps):
                torque = (p_ref - x) * kp + (v_ref - v) * kd + t_ff
                if torque > t_max:
                    torque = t_max
                elif torque < -t_max:
                    torque = -t_max
                v += (v * neg_friction + torque) * gain
                if stick:  # dry friction slows, and never reverses, the motion
                    v = math.copysign(max(abs(v) - stick, 0.0), v)
                x += v * h
            q[row], dq[row], tau[row] = x, v, torque

    def hear(self, frames: Sequence[tuple[int, bytes]], now: float) -> None:
        """Note when each motor last heard a frame, before its watchdog looks.

        Real firmware hears a frame the moment it arrives; a simulated one may only run
        later (its process was not scheduled), and its watchdog must not take the delay
        for the master's silence.
        """
        if self._timeout is None:
            return
        for can_id, _ in frames:
            row = self.row_of.get(can_id & CAN_EFF_MASK)
            if row is not None and not self.motors[row].silent:
                self._heard[row] = now

    def _watchdog(self, now: float) -> None:
        assert self._timeout is not None
        timeout, heard = self._timeout, self._heard
        for row, on in enumerate(self.enabled):
            if on and now - heard[row] > timeout:
                self.cmd[row] = [0.0] * 5
                if self._damiao[row]:
                    self.error[row] = DAMIAO_COMM_LOST
                    self.enabled[row] = False
                    self._dirty = True

    def check_trip(self, row: int) -> None:
        """The firmware's over-temperature protection."""
        if self.temperature[row] < self.spec.trip_temperature_c:
            return
        fmt = self.fmt[row]
        if fmt is ReplyFormat.DAMIAO:
            self.error[row] = DAMIAO_ROTOR_OVERTEMP
        elif fmt is ReplyFormat.CUBEMARS:
            self.error[row] = CUBEMARS_OVERTEMP
        self.enabled[row] = False

    # ------------------------------------------------------------------ frames
    def handle(self, frames: Sequence[tuple[int, bytes]]) -> list[tuple[int, bytes]]:
        """Act on a batch of frames, in order; return the replies to send."""
        row_of, motors, enabled, tables = self.row_of, self.motors, self.enabled, self._tables
        answer: list[int] = []
        for can_id, data in frames:
            if can_id & _NOT_STANDARD_DATA:
                continue  # extended, remote or error frame: no motor's
            row = row_of.get(can_id)
            if row is None or motors[row].silent:
                continue  # not addressed to any of these motors, or unplugged
            self.frames += 1
            self._heard[row] = self._last
            if len(data) != FRAME_BYTES:
                continue  # the firmware drops frames of the wrong length
            last = data[7]
            if (last in SPECIAL_BYTES and data[:7] == _FF7
                    and (last != Special.CLEAR_ERROR or self._damiao[row])):
                # Only Damiao knows clear-error: the others take it as a command.
                self._special(row, Special(last))
            elif enabled[row]:
                w = int.from_bytes(data, "big")
                tb = tables[row]
                c = self.cmd[row]
                c[POSITION] = tb.p[w >> 48] + self.zero[row]
                c[VELOCITY] = tb.v[(w >> 36) & 0xFFF]
                c[STIFFNESS] = tb.kp[(w >> 24) & 0xFFF]
                c[DAMPING] = tb.kd[(w >> 12) & 0xFFF]
                c[EFFORT] = tb.t[w & 0xFFF]
            answer.append(row)
        return self._replies(answer)

    def _special(self, row: int, kind: Special) -> None:
        self._dirty = True
        if kind is Special.ENTER_MOTOR_MODE:
            if self.error[row] == 0:
                self.enabled[row] = True
                self.cmd[row] = [0.0] * 5
        elif kind is Special.EXIT_MOTOR_MODE:
            self.enabled[row] = False
            self.cmd[row] = [0.0] * 5
        elif kind is Special.SET_ZERO:
            self.zero[row] = self.q[row]
            self.zero_sets[row] += 1
        elif kind is Special.CLEAR_ERROR:
            self.error[row] = 0
            self.check_trip(row)

    def _replies(self, rows: list[int]) -> list[tuple[int, bytes]]:
        """One reply per row, each in its motor's form."""
        if not rows:
            return []
        if self._dirty:
            self._refresh_header()
        word = self._counts.word
        out: list[tuple[int, bytes]] = []
        for r in rows:
            w = self._header[r] | word(self._tables[r], self.q[r] - self.zero[r], self.dq[r],
                                       self.tau[r])
            data = w.to_bytes(8, "big")
            out.append((self.reply_ids[r], data if self.width[r] == FRAME_BYTES else data[:6]))
        return out

    def _refresh_header(self) -> None:
        """Recompute bytes 0, 6, 7 of every reply (after a state or temperature change)."""
        error = np.array(self.error, dtype=np.int64)
        dm_state = np.where(error != 0, error,
                            np.where(self.enabled, DAMIAO_ENABLED, DAMIAO_DISABLED))
        status = np.where(self._fmt_codes == FORMAT_CODES[ReplyFormat.DAMIAO], dm_state,
                          error)
        header = reply_header(self._fmt_codes, np.array(self.ids, dtype=np.int64), status,
                              np.array(self.temperature), np.array(self.mos_temperature))
        self._header = [(int(b0) << 56) | (int(b6) << 8) | int(b7) for b0, b6, b7 in header]
        self._dirty = False


def raw_id(msg: can.Message) -> int:
    """A python-can message's id in SocketCAN's form (with the EFF/RTR/ERR flags)."""
    can_id = int(msg.arbitration_id)
    if msg.is_extended_id:
        can_id |= CAN_EFF_FLAG
    if msg.is_remote_frame:
        can_id |= CAN_RTR_FLAG
    if msg.is_error_frame:
        can_id |= CAN_ERR_FLAG
    return can_id


def _ordinary_thread() -> None:
    """Simulated motors stand for separate devices: never at the control loop's real-time
    priority or on its CPU, even when started from a thread that has them."""
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setaffinity(0, set(range(os.cpu_count() or 1)))


class SimulatedMotors:
    """Every simulated motor of a robot, one :class:`SimulatedChannel` per bus."""

    def __init__(
        self,
        motors: Sequence[Motor],
        channels: Mapping[str, str],
        spec: SimulationSpec | None = None,
        initial: Mapping[str, float] | None = None,
    ) -> None:
        """``channels``: bus name → virtual channel; ``initial``: joint → motor position."""
        spec = spec or SimulationSpec()
        initial = initial or {}
        self.channels: dict[str, SimulatedChannel] = {}
        for bus, channel in channels.items():
            mine = [m for m in motors if m.bus == bus]
            if mine:
                self.channels[bus] = SimulatedChannel(
                    channel, mine, [initial.get(m.joint, m.zero_offset) for m in mine], spec
                )
        self._by_joint = {sm.joint: sm for ch in self.channels.values() for sm in ch.motors}
        for joint in spec.silent_joints:
            if joint in self._by_joint:
                self._by_joint[joint].silent = True
        self.running = False
        self.placement = "threads in the driver's process (python-can virtual bus)"

    @property
    def pids(self) -> dict[str, int]:
        """None of its own: the firmware runs in threads of the driver's process."""
        return {}

    def motor(self, joint: str) -> SimulatedMotor:
        """The simulated motor of ``joint``."""
        try:
            return self._by_joint[joint]
        except KeyError:
            raise KeyError(f"no simulated motor drives {joint!r}; known: "
                           f"{sorted(self._by_joint)}") from None

    @property
    def motors(self) -> list[SimulatedMotor]:
        """Every simulated motor."""
        return list(self._by_joint.values())

    def enabled(self) -> list[str]:
        """Joints whose motor is in motor mode."""
        return [m.joint for m in self.motors if m.enabled]

    def start(self) -> None:
        """Start every channel's thread."""
        for ch in self.channels.values():
            ch.start()
        self.running = True

    def stop(self) -> None:
        """Stop every channel's thread (idempotent)."""
        for ch in self.channels.values():
            ch.stop()
        self.running = False
