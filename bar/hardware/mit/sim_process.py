"""Simulated motors in their own processes, one per bus, behind a :class:`SocketPairBus`.

The control loop's time is its own: the simulated firmware of each bus runs in a child
process (``python -m bar.hardware.mit._firmware``) and talks to the driver over a
:mod:`~bar.hardware.mit.socket_bus` pair, so the driver sends and receives through a
kernel socket as it does on SocketCAN. A second socket pair carries control requests
(tests and ``bar`` users make a motor fall silent, overheat or report an error, and read
its state) as pickled tuples, one per datagram.

A firmware process never outlives the driver: it asks the kernel for SIGKILL when its
parent dies (``PR_SET_PDEATHSIG``), and it exits when either socket reaches end of file.
It runs at normal scheduling and, when the loop is pinned to some CPUs and others exist,
on the others (:attr:`FirmwareProcesses.placement` says where).

:class:`FirmwareProcesses` has the interface of
:class:`~bar.hardware.mit.sim_motors.SimulatedMotors` (``motor(joint)``, ``motors``,
``enabled()``, ``start``, ``stop``), plus :meth:`FirmwareProcesses.driver_bus` and
:meth:`FirmwareProcesses.kill` (a motor process dying mid-run).
"""

from __future__ import annotations

import contextlib
import os
import pickle
import select
import signal
import socket
import subprocess
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from bar.errors import HardwareError
from bar.hardware.mit.mapping import Motor
from bar.hardware.mit.sim_motors import SimulationSpec
from bar.hardware.mit.socket_bus import SocketPairBus, bus_pair

FIRMWARE_PRIORITY_BELOW = 10
"""SCHED_FIFO priority of the firmware processes below the loop's, when it has one."""
FIRMWARE_PRIORITY = 50
"""Their SCHED_FIFO priority when the loop has none (where permitted; else normal)."""
READY_TIMEOUT_S = 60.0
"""How long a firmware process may take to import and answer (a loaded machine)."""
_CTL_MAX = 1 << 16
_SETTERS = frozenset({"silent", "overheat", "set_error"})


# ============================================================================== parent
class RemoteMotor:
    """One motor of a firmware process, with :class:`SimulatedMotor`'s interface."""

    def __init__(self, proc: FirmwareProcess, row: int, motor: Motor) -> None:
        self._proc = proc
        self._row = row
        self.motor = motor

    @property
    def joint(self) -> str:
        """The joint this motor drives."""
        return self.motor.joint

    def _get(self, key: str) -> Any:
        return self._proc.request("get", self._row)[key]

    @property
    def silent(self) -> bool:
        """When True the motor neither answers nor acts on frames (unplugged, or dead)."""
        return bool(self._get("silent"))

    @silent.setter
    def silent(self, value: bool) -> None:
        self._proc.request("silent", self._row, bool(value))

    @property
    def enabled(self) -> bool:
        """Whether the motor is in motor mode."""
        return bool(self._get("enabled"))

    @property
    def position(self) -> float:
        """Encoder position as the motor reports it (motor space, rad)."""
        return float(self._get("position"))

    @property
    def velocity(self) -> float:
        """rad/s, motor space."""
        return float(self._get("velocity"))

    @property
    def torque(self) -> float:
        """The torque applied in the last step, N m."""
        return float(self._get("torque"))

    @property
    def temperature(self) -> float:
        """Rotor (motor) temperature, °C."""
        return float(self._get("temperature"))

    @property
    def error(self) -> int:
        """The error code it reports, 0 if none."""
        return int(self._get("error"))

    @property
    def last_command(self) -> tuple[float, float, float, float, float]:
        """The latched command: position, velocity, kp, kd, torque (motor space)."""
        return tuple(self._get("last_command"))  # type: ignore[return-value]

    @property
    def zero_sets(self) -> int:
        """How many set-zero frames this motor obeyed."""
        return int(self._get("zero_sets"))

    def overheat(self, temperature_c: float) -> None:
        """Hold the motor at ``temperature_c`` (the firmware trips at its trip temperature)."""
        self._proc.request("overheat", self._row, float(temperature_c))

    def set_error(self, code: int) -> None:
        """Report error ``code`` and leave motor mode (ValueError for a code the form lacks)."""
        self._proc.request("set_error", self._row, int(code))


class FirmwareProcess:
    """The simulated firmware of one bus: a child of the launcher process."""

    def __init__(self, bus: str, motors: Sequence[Motor], initial: Sequence[float],
                 spec: SimulationSpec) -> None:
        self.bus = bus
        self.motor_list = list(motors)
        self.initial = list(initial)
        self.spec = spec
        self.motors = [RemoteMotor(self, i, m) for i, m in enumerate(motors)]
        self.info: dict[str, Any] = {}
        self.started = False
        self.dead = False
        self._ctl: socket.socket | None = None
        self._driver_end: socket.socket | None = None
        self._queued: list[tuple[Any, ...]] = []
        self.final_enabled: list[bool] = []
        """Which motors were in motor mode when the process was stopped."""
        self._child_fds: tuple[socket.socket, socket.socket] | None = None

    def prepare(self) -> tuple[int, int]:
        """Make the bus and control socket pairs; the child's two descriptors."""
        self._driver_end, firmware_end = bus_pair(self.bus)
        self._ctl, ctl_child = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        self._child_fds = (firmware_end, ctl_child)
        return firmware_end.fileno(), ctl_child.fileno()

    def setup(self, placement: dict[str, Any]) -> None:
        """Close the child's ends here and tell the child its motors."""
        if self._child_fds is not None:
            for sock in self._child_fds:
                sock.close()
            self._child_fds = None
        assert self._ctl is not None
        silent = [i for i, m in enumerate(self.motor_list) if m.joint in self.spec.silent_joints]
        self._ctl.sendall(pickle.dumps(("setup", self.bus, self.motor_list, self.initial,
                                        self.spec, silent, placement)))

    def wait_ready(self) -> None:
        """Wait for the child's ready answer (or raise :class:`HardwareError`)."""
        self.info = self._answer(READY_TIMEOUT_S, "start")
        self.started = True
        queued, self._queued = self._queued, []
        for request in queued:
            self.request(*request)

    def driver_bus(self) -> SocketPairBus:
        """The driver's end of the bus (once)."""
        if self._driver_end is None:
            raise HardwareError(f"simulated motors on {self.bus}: bus already taken")
        sock, self._driver_end = self._driver_end, None
        return SocketPairBus(self.bus, sock)

    def request(self, op: str, *args: Any) -> Any:
        """One control request; its answer (ValueError from the child is raised here)."""
        if not self.started and op in _SETTERS and self._ctl is None:
            self._queued.append((op, *args))  # before start: done once it runs
            return None
        if self._ctl is None or self.dead:
            raise HardwareError(f"simulated motors on {self.bus} are not running")
        self._ctl.sendall(pickle.dumps((op, *args)))
        return self._answer(10.0, op)

    def _answer(self, timeout: float, what: str) -> Any:
        assert self._ctl is not None
        ready, _, _ = select.select([self._ctl], [], [], timeout)
        data = self._ctl.recv(_CTL_MAX) if ready else b""
        if not data:
            self.dead = bool(ready)
            raise HardwareError(f"simulated motors on {self.bus}: no answer to {what} "
                                f"({'the process is gone' if ready else 'timed out'})")
        kind, value = pickle.loads(data)
        if kind == "value_error":
            raise ValueError(value)
        return value

    @property
    def alive(self) -> bool:
        """Whether the child is running."""
        return self.started and not self.dead and self._ctl is not None

    def kill(self) -> None:
        """SIGKILL the child, as a motor that loses power does; return once it is gone."""
        pid = self.info.get("pid")
        if not self.alive or not pid:
            return
        with contextlib.suppress(ProcessLookupError):
            os.kill(pid, signal.SIGKILL)
        assert self._ctl is not None
        select.select([self._ctl], [], [], 10.0)  # end of file once the kernel closed it
        self.dead = True

    def stop(self) -> None:
        """Note which motors are in motor mode, close the sockets (the child then exits)."""
        if self.alive:
            with contextlib.suppress(HardwareError, OSError):
                self.final_enabled = list(self.request("all"))
        for sock in (self._ctl, self._driver_end, *(self._child_fds or ())):
            if sock is not None:
                sock.close()
        self._ctl = self._driver_end = None
        self._child_fds = None
        self.started = False


class FirmwareProcesses:
    """Every simulated motor of a robot, one :class:`FirmwareProcess` per bus.

    One launcher process is started (``python -m bar.hardware.mit._firmware``); it imports
    once and forks a child per bus, so start-up costs one interpreter, not one per bus.
    """

    def __init__(self, motors: Sequence[Motor], buses: Sequence[str],
                 spec: SimulationSpec | None = None,
                 initial: Mapping[str, float] | None = None) -> None:
        spec = spec or SimulationSpec()
        initial = initial or {}
        self.spec = spec
        self.processes: dict[str, FirmwareProcess] = {}
        for bus in buses:
            mine = [m for m in motors if m.bus == bus]
            if mine:
                self.processes[bus] = FirmwareProcess(
                    bus, mine, [initial.get(m.joint, m.zero_offset) for m in mine], spec)
        self._by_joint = {rm.joint: rm for p in self.processes.values() for rm in p.motors}
        self.launcher: subprocess.Popen[bytes] | None = None
        self._launcher_pid = 0
        self.running = False
        self.placement = ""
        """Where the firmware processes run (CPUs, scheduling), once started."""

    def motor(self, joint: str) -> RemoteMotor:
        """The simulated motor of ``joint``."""
        try:
            return self._by_joint[joint]
        except KeyError:
            raise KeyError(f"no simulated motor drives {joint!r}; known: "
                           f"{sorted(self._by_joint)}") from None

    @property
    def motors(self) -> list[RemoteMotor]:
        """Every simulated motor."""
        return list(self._by_joint.values())

    @property
    def pids(self) -> dict[str, int]:
        """Bus → pid of its firmware process, and ``launcher`` → the launcher's."""
        out = {b: int(p.info["pid"]) for b, p in self.processes.items() if p.info}
        if self._launcher_pid:
            out["launcher"] = self._launcher_pid
        return out

    def enabled(self) -> list[str]:
        """Joints whose motor is in motor mode (after stop: when it stopped; a process
        that was killed counts as none)."""
        out: list[str] = []
        for p in self.processes.values():
            states = p.request("all") if p.alive else p.final_enabled  # after stop: as left
            out += [m.joint for m, on in zip(p.motor_list, states, strict=False) if on]
        return out

    def start(self) -> None:
        """Start the launcher, tell each child its motors, wait until each answers."""
        placement = _placement_for_children()
        try:
            fds = [fd for p in self.processes.values() for fd in p.prepare()]
            root = str(Path(__file__).resolve().parents[2].parent)
            env = dict(os.environ)
            env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"]
                                        if env.get("PYTHONPATH") else "")
            self.launcher = subprocess.Popen(
                [sys.executable, "-m", "bar.hardware.mit._firmware", *map(str, fds)],
                pass_fds=fds, stdin=subprocess.DEVNULL, env=env,
            )
            self._launcher_pid = self.launcher.pid
            for p in self.processes.values():
                p.setup(placement)
            for p in self.processes.values():
                p.wait_ready()
        except BaseException:
            self.stop()
            raise
        self.running = True
        where = sorted({c for p in self.processes.values() for c in p.info.get("cpus", [])})
        sched = sorted({str(p.info.get("scheduler")) for p in self.processes.values()})
        avoid = placement["avoid_cpus"]
        self.placement = (f"{len(self.processes)} firmware processes on CPU "
                          f"{','.join(map(str, where))} ({', '.join(sched)})"
                          + (f", away from the loop's CPU {','.join(map(str, avoid))}"
                             if avoid else "; the loop is not pinned: CPUs shared"))

    def driver_bus(self, bus: str) -> SocketPairBus:
        """The driver's end of ``bus``."""
        return self.processes[bus].driver_bus()

    def kill(self, bus: str) -> None:
        """SIGKILL the firmware process of ``bus`` (its motors fall silent at once)."""
        self.processes[bus].kill()

    def stop(self) -> None:
        """Stop every process and the launcher (idempotent)."""
        for p in self.processes.values():
            p.stop()
        if self.launcher is not None:
            try:
                self.launcher.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.launcher.kill()
                self.launcher.wait(timeout=5)
            self.launcher = None
        self.running = False


def _placement_for_children() -> dict[str, Any]:
    """Where children should run: off the loop's CPUs; real time just below the loop's."""
    cpus = set(os.sched_getaffinity(0))
    every = set(range(os.cpu_count() or 1))
    avoid = sorted(cpus) if cpus != every and every - cpus else []
    priority = FIRMWARE_PRIORITY
    with contextlib.suppress(AttributeError, OSError):
        if os.sched_getscheduler(0) == os.SCHED_FIFO:
            priority = max(1, os.sched_getparam(0).sched_priority - FIRMWARE_PRIORITY_BELOW)
    return {"avoid_cpus": avoid, "fifo_priority": priority}
