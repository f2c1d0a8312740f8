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
with ``tau`` from the MIT law (:func:`bar.hardware.mit_law.mit_torque`) of the latched
command, clipped to the model's torque range; a motor out of motor mode or in an error
state produces no torque.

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
from numpy.typing import NDArray

from bar.control.interfaces import DAMPING, EFFORT, POSITION, STIFFNESS, VELOCITY
from bar.hardware.mit.codec import (
    DAMIAO_DISABLED,
    DAMIAO_ENABLED,
    FORMAT_CODES,
    FRAME_BYTES,
    ReplyFormat,
    Special,
    decode_commands,
    pack_replies,
    reply_header,
    special_kind,
)
from bar.hardware.mit.mapping import Motor, MotorMap
from bar.hardware.mit.simulation_spec import SimulationSpec
from bar.hardware.mit_law import mit_torque

log = logging.getLogger(__name__)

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
    """The motors on one CAN channel, answering in a thread."""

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
        self.width = [6 if f is ReplyFormat.MIT6 else FRAME_BYTES for f in self.fmt]
        self._all_rows = list(range(k))
        self._reply = np.zeros((k, FRAME_BYTES), dtype=np.uint8)
        self._header = np.zeros((k, 3), dtype=np.uint8)
        self._dirty = True
        """Whether a motor's state, error or temperature changed since the last reply."""
        self.ids = np.array([m.can_id for m in motors], dtype=np.int64)
        self.reply_ids = [m.reply_id for m in motors]
        self.row_of = {m.can_id: i for i, m in enumerate(motors)}
        self.q = np.array(initial, dtype=np.float64)
        self.dq = np.zeros(k)
        self.tau = np.zeros(k)
        self.zero = np.zeros(k)
        self.cmd = np.zeros((k, 5))
        self.enabled = np.zeros(k, dtype=bool)
        self.error = np.zeros(k, dtype=np.int64)
        self.temperature = np.full(k, spec.ambient_temperature_c)
        self.mos_temperature = np.full(k, spec.ambient_temperature_c)
        self.zero_sets = np.zeros(k, dtype=np.int64)
        self.torque_limit = self.map.ranges.t_max.astype(np.float64)
        self.motors = [SimulatedMotor(self, i, m) for i, m in enumerate(motors)]
        self.frames = 0
        self.lock = threading.Lock()
        self._active = np.zeros((k, 5))
        self._scratch = np.zeros(k)
        self._accel = np.zeros(k)
        self._last = time.perf_counter()
        self._heard = np.full(k, self._last)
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
            batch = [msg] if msg is not None else []
            while msg is not None:
                msg = bus.recv(timeout=0.0)
                if msg is not None:
                    batch.append(msg)
            with self.lock:
                now = time.perf_counter()
                self.hear(batch, now)
                self.advance(now)
                replies = self.handle(batch) if batch else []
            for reply in replies:
                try:
                    bus.send(reply)
                except can.CanError:
                    log.warning("simulated motors on %s: could not send a reply", self.channel)

    # ----------------------------------------------------------------- physics
    def advance(self, now: float) -> None:
        """Integrate from the last step to ``now`` (wall clock) under the latched commands."""
        dt = min(now - self._last, 0.05)
        self._last = now
        if self._timeout is not None:
            self._watchdog(now)
        if dt <= 0.0:
            return
        steps = max(1, math.ceil(dt / self.spec.substep_s))
        h = dt / steps
        live = self.enabled & (self.error == 0)
        np.multiply(self.cmd, live[:, None], out=self._active)
        inertia, friction = self.spec.inertia, self.spec.friction
        stick = self.spec.coulomb_friction * h / inertia  # velocity dry friction removes
        for _ in range(steps):
            mit_torque(self._active, self.q, self.dq, self.torque_limit, self.tau,
                       self._scratch)
            np.multiply(self.dq, -friction, out=self._accel)
            self._accel += self.tau
            self._accel *= h / inertia
            self.dq += self._accel
            if stick:  # dry friction slows, and never reverses, the motion
                np.copysign(np.maximum(np.abs(self.dq) - stick, 0.0), self.dq, out=self.dq)
            self.q += self.dq * h

    def hear(self, batch: Sequence[can.Message], now: float) -> None:
        """Note when each motor last heard a frame, before its watchdog looks.

        Real firmware hears a frame the moment it arrives; a simulated one may only run
        later (its process was not scheduled), and its watchdog must not take the delay
        for the master's silence.
        """
        if self._timeout is None:
            return
        for msg in batch:
            row = self.row_of.get(msg.arbitration_id)
            if row is not None and not self.motors[row].silent:
                self._heard[row] = now

    def _watchdog(self, now: float) -> None:
        assert self._timeout is not None
        lost = self.enabled & (now - self._heard > self._timeout)
        for row in np.flatnonzero(lost):
            self.cmd[row] = 0.0
            if self.fmt[row] is ReplyFormat.DAMIAO:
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
    def handle(self, batch: Sequence[can.Message]) -> list[can.Message]:
        """Act on a batch of frames; return the replies to send."""
        command_rows: list[int] = []
        command_data: list[bytes] = []
        answer: list[int] = []
        for msg in batch:
            if msg.is_extended_id or msg.is_remote_frame or msg.is_error_frame:
                continue
            row = self.row_of.get(msg.arbitration_id)
            if row is None:
                continue  # not addressed to any of these motors
            motor = self.motors[row]
            if motor.silent:
                continue
            self.frames += 1
            self._heard[row] = self._last
            data = bytes(msg.data)
            if len(data) != FRAME_BYTES:
                continue  # the firmware drops frames of the wrong length
            kind = special_kind(data)
            if kind is Special.CLEAR_ERROR and self.fmt[row] is not ReplyFormat.DAMIAO:
                kind = None  # only Damiao knows this one: the others take it as a command
            if kind is not None:
                self._dirty = True
            if kind is Special.ENTER_MOTOR_MODE:
                if self.error[row] == 0:
                    self.enabled[row] = True
                    self.cmd[row] = 0.0
            elif kind is Special.EXIT_MOTOR_MODE:
                self.enabled[row] = False
                self.cmd[row] = 0.0
            elif kind is Special.SET_ZERO:
                self.zero[row] = self.q[row]
                self.zero_sets[row] += 1
            elif kind is Special.CLEAR_ERROR:
                self.error[row] = 0
                self.check_trip(row)
            elif self.enabled[row]:
                command_rows.append(row)
                command_data.append(data)
            answer.append(row)
        if command_rows:
            frames = np.frombuffer(b"".join(command_data), dtype=np.uint8).reshape(-1, 8)
            if command_rows == self._all_rows:
                idx: NDArray[np.intp] | slice = slice(None)
                ranges = self.map.ranges
            else:
                idx = np.array(command_rows, dtype=np.intp)
                ranges = self.map.ranges.take(idx)
            c = decode_commands(frames, ranges)
            self.cmd[idx, POSITION] = c.p + self.zero[idx]
            self.cmd[idx, VELOCITY] = c.v
            self.cmd[idx, STIFFNESS] = c.kp
            self.cmd[idx, DAMPING] = c.kd
            self.cmd[idx, EFFORT] = c.t
        return self._replies(answer)

    def _replies(self, rows: list[int]) -> list[can.Message]:
        """One reply per row, each in its motor's form."""
        if not rows:
            return []
        if self._dirty:
            self._refresh_header()
        if rows == self._all_rows:
            idx: NDArray[np.intp] | slice = slice(None)
            ranges = self.map.ranges
            out = self._reply
        else:
            idx = np.array(rows, dtype=np.intp)
            ranges = self.map.ranges.take(idx)
            out = np.empty((len(rows), FRAME_BYTES), dtype=np.uint8)
        pack_replies(self.q[idx] - self.zero[idx], self.dq[idx], self.tau[idx], ranges,
                     self._header[idx], out)
        raw = out.tobytes()
        return [
            can.Message(arbitration_id=self.reply_ids[r], data=raw[8 * k:8 * k + self.width[r]],
                        is_extended_id=False)
            for k, r in enumerate(rows)
        ]

    def _refresh_header(self) -> None:
        """Recompute bytes 0, 6, 7 of every reply (after a state or temperature change)."""
        dm_state = np.where(self.error != 0, self.error,
                            np.where(self.enabled, DAMIAO_ENABLED, DAMIAO_DISABLED))
        status = np.where(self._fmt_codes == FORMAT_CODES[ReplyFormat.DAMIAO], dm_state,
                          self.error)
        self._header = reply_header(self._fmt_codes, self.ids, status, self.temperature,
                                    self.mos_temperature)
        self._dirty = False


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
