"""The ``mit_can`` driver: MIT-mode motors on one python-can bus per channel.

**start** opens every bus (a bus that cannot be opened, or a bitrate the adapter refuses,
is a :class:`~bar.errors.HardwareError` naming the bus), sends enter-motor-mode to every
motor, up to ``start_attempts`` times to those that have not answered, and refuses to
start — naming the silent motors, or those reporting a fault — unless every motor answers
healthy. It then sends each motor a zero-torque command, and a keeper thread repeats it
until the loop's first write (at most :data:`KEEP_AT_MOST_S`), so that the motors'
watchdogs do not run out while the caller gets ready.

**write** (every tick) encodes all commands at once, sends them all, then waits on every
bus at once until every motor has answered or ``reply_window_ms`` has passed, filing each
reply through an id table (the newest per motor). **read** (next tick) takes what came
late — or, when nothing was written since the last read, asks the motors again with the
commands they hold, so the state is fresh — decodes every fresh reply in one go, converts
to joint space and stamps ``last_update``. A motor silent for
``reply_timeout_ms``, or reporting a fault state or an over-temperature, gets
``motor_fault`` set with a message, which the safety monitor turns into a fault naming the
joint. Nothing here raises while running: bus errors, replies from unknown ids and frames
of the wrong length are counted (:attr:`MitCanHardware.counters`) and logged once.

**stop** — on a normal exit, Ctrl-C, or an exception anywhere — sends exit-motor-mode to
every motor (twice to those that do not confirm), closes the buses and stops the
simulated motors. It is idempotent, also runs from ``atexit``, defers a second Ctrl-C until
every motor was told, and a SIGTERM or SIGHUP while the driver runs becomes ``SystemExit``
so that ``finally`` blocks run instead of the process dying with motors enabled.
"""

from __future__ import annotations

import atexit
import logging
import math
import os
import select
import signal
import threading
import time
from collections.abc import Sequence
from types import FrameType
from typing import Any, Protocol

import can
import numpy as np
from numpy.typing import NDArray

from bar.control.limits import JointLimits
from bar.errors import HardwareError
from bar.hardware.base import HardwareState
from bar.hardware.mit.buses import Bus, BusCounters, Counters
from bar.hardware.mit.canbus import drain, open_bus
from bar.hardware.mit.codec import (
    ReplyDecoder,
    Special,
    decode_replies,
    encode_commands,
    special_frame,
)
from bar.hardware.mit.faults import MotorFaults
from bar.hardware.mit.keeper import KEEP_AT_MOST_S, Keeper
from bar.hardware.mit.mapping import Motor, MotorMap
from bar.hardware.mit.sim_motors import SimulatedMotors, SimulationSpec
from bar.hardware.mit.sim_process import FirmwareProcesses

log = logging.getLogger(__name__)

__all__ = ["KEEP_AT_MOST_S", "BusCounters", "Counters", "DriverSettings", "MitCanHardware"]


class DriverSettings(Protocol):
    """What the driver reads from its configuration.

    :class:`~bar.hardware.mit.spec.MitCanHardwareSpec` provides it; the driver names only
    this protocol, so the spec can build the driver without the two importing each other.
    """

    reply_timeout_ms: float
    reply_window_ms: float
    start_timeout_ms: float
    start_attempts: int
    send_timeout_ms: float
    simulation: SimulationSpec

    def resolve(self, joints: Sequence[JointLimits]) -> tuple[list[Motor], list[tuple[str, str]]]:
        """The motor for each joint, and the problems found resolving them."""
        ...

    def buses(self) -> list[str]:
        """The bus names the motors are on, in order."""
        ...

    def simulated(self, bus: str) -> bool:
        """Whether the bus is simulated firmware rather than a real interface."""
        ...

    def bus_settings(self, bus: str) -> tuple[str, int, dict[str, Any]]:
        """python-can interface, bitrate and extra options for one bus."""
        ...


class MitCanHardware:
    """MIT-mode CAN motors behind the :class:`~bar.hardware.Hardware` protocol."""

    def __init__(self, spec: DriverSettings, joints: Sequence[JointLimits]) -> None:
        motors, problems = spec.resolve(joints)
        if problems:
            raise HardwareError("; ".join(message for _, message in problems))
        self.spec = spec
        self.motors = motors
        self.map = MotorMap(motors)
        n = len(motors)
        self.joint_names: Sequence[str] = tuple(j.name for j in joints)
        self.state = HardwareState.zeros(n)
        self.state.has_imu = False
        self.counters = Counters()
        tag = f"bar-sim-{os.getpid()}-{id(self):x}"
        self._buses: list[Bus] = []
        sim_channels: dict[str, str] = {}
        for name in spec.buses():
            channel = f"{tag}-{name}" if spec.simulated(name) else name
            if spec.simulated(name):
                sim_channels[name] = channel
            self._buses.append(Bus(name, channel, [m for m in motors if m.bus == name]))
        self.sim: SimulatedMotors | FirmwareProcesses | None = None
        if sim_channels and spec.simulation.process:
            self.sim = FirmwareProcesses(motors, list(sim_channels), spec.simulation)
        elif sim_channels:
            self.sim = SimulatedMotors(motors, sim_channels, spec.simulation)
        """The simulated motors of the virtual buses (None if there are none)."""
        # Per-frame bookkeeping goes to bytearrays (plain indexing, no numpy scalar per
        # frame); the numpy views over the same memory are what the per-tick code uses.
        self._rx_buf = bytearray(8 * n)
        self._rx = np.frombuffer(self._rx_buf, dtype=np.uint8).reshape(n, 8)
        self._len_buf = bytearray(n)
        self._rx_len = np.frombuffer(self._len_buf, dtype=np.uint8)
        self._fresh_buf = bytearray(n)
        self._fresh = np.frombuffer(self._fresh_buf, dtype=np.bool_)
        self._replied_buf = bytearray(n)
        self._replied = np.frombuffer(self._replied_buf, dtype=np.bool_)
        self._frames = np.zeros((n, 8), dtype=np.uint8)
        self._frames_view = memoryview(self._frames.data).cast("B")
        self._written = False
        """Whether commands went out since the last read (else read asks the motors)."""
        self._zero_cmd = np.zeros((n, 5))
        self._decoder = ReplyDecoder(self.map.formats, self.map.ranges)
        self.faults = MotorFaults(motors, self.map, spec.reply_timeout_ms)
        """Each motor's last status and temperature, and why it is faulted."""
        self.temperature = self.faults.temperature
        """Last reported temperature of each motor (°C; NaN: its form reports none)."""
        self._window = spec.reply_window_ms / 1000.0
        self._send_timeout = spec.send_timeout_ms / 1000.0
        self._running = False
        self._opened = False
        self._signals: dict[int, Any] = {}
        self._keeper: Keeper | None = None
        self.exit_report = ""
        """What the last stop did (e.g. 'exit motor mode: 23 of 23 motors confirmed')."""

    # ------------------------------------------------------------------ helpers
    def channel_of(self, bus: str) -> str:
        """The python-can channel a bus is opened on (private names for simulated buses)."""
        for b in self._buses:
            if b.name == bus:
                return b.channel
        raise KeyError(f"no bus {bus!r}; buses: {[b.name for b in self._buses]}")

    def bus_counters(self) -> dict[str, dict[str, int]]:
        """Bus name → its frame counters."""
        return {b.name: b.counts.as_dict() for b in self._buses}

    def diagnostics(self) -> dict[str, float]:
        """Counters and the motors' state, for ``/diagnostics``."""
        out: dict[str, float] = {k: float(v) for k, v in self.counters.as_dict().items()}
        out["motors_faulted"] = float(self.state.motor_fault.sum())
        finite = self.temperature[np.isfinite(self.temperature)]
        if finite.size:
            out["max_temperature_c"] = float(finite.max())
        return out

    def _send(self, b: Bus, msg: can.Message) -> bool:
        assert b.bus is not None
        try:
            b.bus.send(msg, timeout=self._send_timeout)
        except (can.CanError, OSError, ValueError) as exc:
            self.counters.send_errors += 1
            b.counts.send_errors += 1
            self._warn_once(b, "send", "send failed on %s: %s", b.name, exc)
            return False
        self.counters.frames_sent += 1
        b.counts.sent += 1
        return True

    def _warn_once(self, b: Bus, key: object, fmt: str, *args: object) -> None:
        if key not in b.warned:
            b.warned.add(key)
            log.warning(fmt + " (counted; further ones are not logged)", *args)

    def _route(self, b: Bus, msg: can.Message) -> int:
        """File one received frame; the motor index, or -1 (counted and logged once)."""
        data = msg.data
        n = len(data)
        row = b.table.get(msg.arbitration_id)
        if (row is not None and (n == 8 or n == 6) and not msg.is_error_frame
                and not msg.is_extended_id and not msg.is_remote_frame):
            i = row[data[0]]
            if i >= 0:
                o = 8 * i
                self._rx_buf[o:o + n] = data
                self._len_buf[i] = n
                self._fresh_buf[i] = 1
                self.counters.frames_received += 1
                b.counts.received += 1
                return i
        return self._reject(b, msg)

    def _reject(self, b: Bus, msg: can.Message) -> int:
        """Count a frame that is no motor's reply."""
        if msg.is_error_frame:
            self.counters.error_frames += 1
            return -1
        data = msg.data
        n = len(data)
        if msg.is_remote_frame or msg.is_extended_id:
            self.counters.unknown_id += 1
            b.counts.unknown_id += 1
            self._warn_once(b, ("id", msg.arbitration_id), "%s: frame with id 0x%X from no "
                            "known motor", b.name, msg.arbitration_id)
            return -1
        if n != 6 and n != 8:
            self.counters.bad_length += 1
            b.counts.bad_length += 1
            self._warn_once(b, ("len", n), "%s: %d-byte frame from id 0x%X (replies are 6 or "
                            "8 bytes)", b.name, n, msg.arbitration_id)
            return -1
        self.counters.unknown_id += 1
        b.counts.unknown_id += 1
        self._warn_once(b, ("id", msg.arbitration_id, data[0]), "%s: reply from unknown "
                        "motor (id 0x%X, byte 0 0x%02X)", b.name, msg.arbitration_id, data[0])
        return -1

    def _take(self, b: Bus, want: NDArray[np.bool_] | None, timeout: float) -> bool:
        """Read one frame from ``b`` (waiting up to ``timeout``); False when none came."""
        assert b.bus is not None
        try:
            msg = b.bus.recv(timeout=timeout)
        except (can.CanError, OSError) as exc:
            self._warn_once(b, "recv", "receive failed on %s: %s", b.name, exc)
            b.pending = 0
            return False
        if msg is None:
            return False
        i = self._route(b, msg)
        if i >= 0 and not self._replied_buf[i]:
            self._replied_buf[i] = 1
            if want is None or want[i]:
                b.pending -= 1
        return True

    def _collect(self, deadline: float, want: NDArray[np.bool_] | None = None) -> None:
        """Take replies until every motor in ``want`` answered or ``deadline`` passed.

        Every bus is waited on at once (``select`` on their descriptors, as on SocketCAN);
        a bus without a descriptor is read on its own after them.
        """
        replied = self._replied
        waiting: list[Bus] = []
        for b in self._buses:
            if b.bus is None:
                continue
            missing = ~replied[b.index]
            if want is not None:
                missing &= want[b.index]
            b.pending = int(np.count_nonzero(missing))
            if b.pending:
                waiting.append(b)
        polled = {b.fd: b for b in waiting if b.fd >= 0}
        while polled:
            remaining = deadline - _now()
            try:
                ready, _, _ = select.select(list(polled), [], [], max(remaining, 0.0))
            except (OSError, ValueError):
                break
            if not ready:
                break
            for fd in ready:
                b = polled[fd]
                while b.pending > 0 and self._take(b, want, 0.0):
                    pass
                if b.pending <= 0:
                    del polled[fd]
        for b in waiting:
            if b.fd < 0:
                while b.pending > 0:
                    remaining = deadline - _now()
                    if remaining <= 0 or not self._take(b, want, remaining):
                        break
        # What came beyond the replies waited for is taken by the next read.

    def _drain_all(self, late: bool = False) -> int:
        n = 0
        for b in self._buses:
            if b.bus is None:
                continue
            before = n
            while True:
                try:
                    msg = b.bus.recv(timeout=0.0)
                except (can.CanError, OSError):
                    break
                if msg is None:
                    break
                i = self._route(b, msg)
                if i >= 0:
                    self._replied_buf[i] = 1
                    n += 1
            if late:
                b.counts.late += n - before
        return n

    def _send_special(self, kind: Special, which: NDArray[np.bool_] | None = None) -> None:
        frame = special_frame(kind)
        for b in self._buses:
            if b.bus is None:
                continue
            for m, msg in zip(b.motors, b.messages, strict=True):
                if which is None or which[m.index]:
                    msg.data[:] = frame
                    self._send(b, msg)

    # -------------------------------------------------------------------- start
    def start(self) -> None:
        """Open the buses and enter motor mode on every motor, or refuse (see module doc)."""
        if self._running:
            return
        try:
            self._open()
            self._enable()
        except BaseException:
            self._shutdown()
            raise
        self._running = True
        atexit.register(self.stop)
        self._catch_signals()
        self._keeper = Keeper(self)
        self._keeper.start()

    def _open(self) -> None:
        if self.sim is not None:
            self.sim.start()
        self._opened = True
        for b in self._buses:
            interface, bitrate, options = self.spec.bus_settings(b.name)
            if isinstance(self.sim, FirmwareProcesses) and b.name in self.sim.processes:
                b.bus = self.sim.driver_bus(b.name)
            else:
                b.bus = open_bus(interface, b.channel, bitrate, options)
            try:
                b.fd = int(b.bus.fileno())
            except (NotImplementedError, OSError, ValueError):
                b.fd = -1
            drain(b.bus)

    def _enable(self) -> None:
        n = self.map.n
        self._replied[:] = False
        timeout = self.spec.start_timeout_ms / 1000.0
        # The zero-torque command, encoded once: motors already up get it on every retry,
        # so that their CAN watchdog does not run out while others are still asked.
        encode_commands(*self.map.commands_to_motor(self._zero_cmd), self.map.ranges,
                        out=self._frames)
        for attempt in range(self.spec.start_attempts):
            if attempt:
                self._send_frames(self._replied.copy())
            self._send_special(Special.ENTER_MOTOR_MODE, ~self._replied)
            self._collect(time.perf_counter() + timeout)
            if self._replied.all():
                break
        silent = [m.label for m in self.motors if not self._replied[m.index]]
        if silent:
            raise HardwareError(
                f"{len(silent)} of {n} motors did not answer enter-motor-mode "
                f"({self.spec.start_attempts} tries, {self.spec.start_timeout_ms:g} ms each): "
                f"{', '.join(silent)}. Check power, wiring, termination, ids and bitrate "
                "(bar can scan lists the ids that answer)"
            )
        self._decode_fresh(0.0)
        bad = self.faults.evaluate(0.0, self.state, report=False)
        if bad:
            raise HardwareError("refusing to start: " + "; ".join(bad))
        self._replied[:] = False
        self._write(self._zero_cmd)
        self._collect(time.perf_counter() + timeout)
        self._written = False

    # ----------------------------------------------------------------- running
    def read(self, time: float) -> None:
        """Take late replies, decode every fresh one, update faults."""
        if not self._running:
            return
        keeper = self._keeper
        if keeper is not None and keeper.alive:
            with keeper.lock:  # the keeper goes on until the loop's first write
                self._read(time)
        else:
            self._read(time)

    def _read(self, time: float) -> None:
        late = self._drain_all(late=True)
        self.counters.late_replies += late
        if not self._written:
            # Nothing was sent since the last read (the first tick, or a stalled loop):
            # ask again with the commands the motors already hold, so that the state is
            # fresh before anyone judges its age.
            self._replied[:] = False
            self._send_frames()
            self._collect(_now() + self.spec.start_timeout_ms / 1000.0)
        self._written = False
        self._decode_fresh(time)
        self.faults.evaluate(time, self.state)
        self.counters.fault_events = self.faults.events

    def write(self, commands: NDArray[np.float64], time: float) -> None:
        """Send every command, then collect replies until the window closes."""
        if not self._running:
            return
        if self._keeper is not None:
            self._keeper.stop()
            self._keeper = None
        self._replied[:] = False
        self._write(commands)
        self._written = True
        self._collect(_now() + self._window)
        missed = 0
        for b in self._buses:  # what each bus still owed when the window closed
            if b.pending > 0:
                b.counts.missed += b.pending
                missed += b.pending
        self.counters.missed_replies += missed

    def _write(self, commands: NDArray[np.float64]) -> None:
        if not math.isfinite(float(commands.sum())):
            bad = ~np.isfinite(commands).all(axis=1)
            self.counters.non_finite_commands += int(bad.sum())
            commands = commands.copy()
            commands[bad] = 0.0  # zero torque: kp = kd = tau = 0
        p, v, kp, kd, t = self.map.commands_to_motor(commands)
        _, moved = encode_commands(p, v, kp, kd, t, self.map.ranges, out=self._frames)
        self.counters.special_frame_collisions += moved
        self._send_frames()

    def _send_frames(self, which: NDArray[np.bool_] | None = None) -> None:
        """Send the encoded commands in ``_frames`` (to the motors in ``which``, or all)."""
        if which is not None:
            for b in self._buses:
                for i, msg in zip(b.rows, b.messages, strict=True):
                    if which[i] and b.bus is not None:
                        msg.data[:] = self._frames_view[8 * i:8 * i + 8]
                        self._send(b, msg)
            return
        raw = self._frames_view
        timeout = self._send_timeout
        sent = 0
        for b in self._buses:
            bus = b.bus
            if bus is None:
                continue
            on_bus = 0
            for i, msg in zip(b.rows, b.messages, strict=True):
                o = 8 * i
                msg.data[:] = raw[o:o + 8]
                try:
                    bus.send(msg, timeout=timeout)
                except (can.CanError, OSError, ValueError) as exc:
                    self.counters.send_errors += 1
                    b.counts.send_errors += 1
                    self._warn_once(b, "send", "send failed on %s: %s", b.name, exc)
                    continue
                on_bus += 1
            b.counts.sent += on_bus
            sent += on_bus
        self.counters.frames_sent += sent

    def _decode_fresh(self, time: float) -> None:
        idx = np.flatnonzero(self._fresh)
        if not idx.size:
            return
        self._fresh[idx] = False
        s = self.state
        if idx.size == self.map.n:  # every motor answered: the preallocated whole-bus path
            r = self._decoder.decode(self._rx, self._rx_len)
            self.map.state_to_joint(slice(None), r.p, r.v, r.t, s.position, s.velocity,
                                    s.effort)
        else:
            r = decode_replies(self._rx[idx], self._rx_len[idx], self.map.formats[idx],
                               self.map.ranges.take(idx))
            self.map.state_to_joint(idx, r.p, r.v, r.t, s.position, s.velocity, s.effort)
        s.last_update[idx] = time
        self.faults.take(idx, r)

    # --------------------------------------------------------------------- stop
    def stop(self) -> None:
        """Exit motor mode on every motor, close the buses (idempotent)."""
        if not self._opened:
            return
        if self._keeper is not None:
            self._keeper.stop()
            self._keeper = None
        self._running = False
        self._shutdown()

    def _shutdown(self) -> None:
        deferred: list[int] = []
        previous = None
        in_main = threading.current_thread() is threading.main_thread()
        if in_main:
            previous = signal.signal(signal.SIGINT, lambda s, f: deferred.append(s))
        try:
            self._exit_motor_mode()
        finally:
            for b in self._buses:
                if b.bus is not None:
                    try:
                        b.bus.shutdown()
                    except Exception:  # closing must go on for the other buses
                        log.exception("closing %s", b.name)
                    b.bus = None
            if self.sim is not None:
                self.sim.stop()
            self._opened = False
            self._restore_signals()
            atexit.unregister(self.stop)
            if in_main:  # None: the handler was not set from Python; Python's default then
                signal.signal(signal.SIGINT,
                              previous if previous is not None else signal.default_int_handler)
        if deferred:
            raise KeyboardInterrupt

    def _exit_motor_mode(self) -> None:
        if not any(b.bus is not None for b in self._buses):
            return
        timeout = self.spec.start_timeout_ms / 1000.0
        self._replied[:] = False
        for _ in range(2):
            self._send_special(Special.EXIT_MOTOR_MODE, ~self._replied)
            self._collect(time.perf_counter() + timeout)
            if self._replied.all():
                break
        n = self.map.n
        confirmed = int(self._replied.sum())
        self.exit_report = f"exit motor mode sent to {n} motors; {confirmed} confirmed"
        if confirmed < n:
            silent = [m.label for m in self.motors if not self._replied[m.index]]
            self.exit_report += f"; no answer from {', '.join(silent)}"
            log.warning("%s", self.exit_report)

    # ------------------------------------------------------------------ signals
    def _catch_signals(self) -> None:
        """Make SIGTERM/SIGHUP raise SystemExit (so ``finally`` runs) while motors are on."""
        if threading.current_thread() is not threading.main_thread():
            return
        for sig in (signal.SIGTERM, signal.SIGHUP):
            if signal.getsignal(sig) is signal.SIG_DFL:
                self._signals[sig] = signal.signal(sig, _raise_exit)

    def _restore_signals(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for sig, handler in self._signals.items():
            signal.signal(sig, handler)
        self._signals.clear()


def _raise_exit(signum: int, frame: FrameType | None) -> None:
    raise SystemExit(128 + signum)


_now = time.perf_counter
