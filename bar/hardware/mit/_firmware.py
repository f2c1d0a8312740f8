"""A simulated firmware process: ``python -m bar.hardware.mit._firmware FD FD [FD FD ...]``.

The launcher (started by :class:`~bar.hardware.mit.sim_process.FirmwareProcesses`) forks
one child per (bus socket, control socket) pair; each child serves its bus with a
:class:`~bar.hardware.mit.sim_motors.SimulatedChannel` until either socket reaches end of
file. A module of its own so that :mod:`~bar.hardware.mit.sim_process`, which the driver
imports, is not also run as ``__main__``.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import pickle
import select
import signal
import socket
import sys
import time
from typing import Any

from bar.hardware.mit.sim_motors import SimulatedChannel
from bar.hardware.mit.socket_bus import FRAME, FRAME_SIZE

_CTL_MAX = 1 << 16
_BATCH_MAX = 256
"""Frames read in one batch at most (a few ticks of a whole bus)."""
_PR_SET_PDEATHSIG = 1


def _die_with_parent() -> None:
    name = ctypes.util.find_library("c")
    if name:
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(name, use_errno=True).prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL),
                                                    0, 0, 0)


def _place(placement: dict[str, Any]) -> dict[str, Any]:
    """Scheduling and CPUs as the parent asked; returns what took effect.

    Simulated firmware stands for separate devices that answer within microseconds: they
    run SCHED_FIFO where permitted (just below the loop when it has real time too), on the
    CPUs the loop leaves; where real time is not permitted, at normal scheduling.
    """
    priority = int(placement.get("fifo_priority", 0))
    try:
        if priority > 0:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        else:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (AttributeError, OSError):
        with contextlib.suppress(AttributeError, OSError):
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    every = set(range(os.cpu_count() or 1))
    want = (every - set(placement.get("avoid_cpus", []))) or every
    with contextlib.suppress(AttributeError, OSError):
        os.sched_setaffinity(0, want)
    policy = os.sched_getscheduler(0)
    sched = (f"SCHED_FIFO {os.sched_getparam(0).sched_priority}" if policy == os.SCHED_FIFO
             else "SCHED_OTHER")
    return {"pid": os.getpid(), "cpus": sorted(os.sched_getaffinity(0)), "scheduler": sched}


def _state(ch: SimulatedChannel, row: int) -> dict[str, Any]:
    return {"silent": ch.motors[row].silent, "enabled": bool(ch.enabled[row]),
            "position": float(ch.q[row] - ch.zero[row]), "velocity": float(ch.dq[row]),
            "torque": float(ch.tau[row]), "temperature": float(ch.temperature[row]),
            "error": int(ch.error[row]), "last_command": ch.motors[row].last_command,
            "zero_sets": int(ch.zero_sets[row])}


def _control(ch: SimulatedChannel, request: tuple[Any, ...]) -> Any:
    op, *args = request
    if op == "all":
        return [bool(e) for e in ch.enabled]
    row = int(args[0])
    if op == "get":
        return _state(ch, row)
    if op == "silent":
        ch.motors[row].silent = bool(args[1])
    elif op == "overheat":
        ch.motors[row].overheat(float(args[1]))
    elif op == "set_error":
        ch.motors[row].set_error(int(args[1]))
    else:
        raise ValueError(f"unknown request {op!r}")
    return None


def serve(bus_fd: int, ctl_fd: int) -> int:
    """The child's main loop: answer frames and control requests until either closes.

    Frames are read and written as SocketCAN's 16-byte ``struct can_frame`` straight from
    and to the socket (``recv_into`` a preallocated buffer, one ``send`` per reply): no
    python-can message is built here, since the per-frame Python objects were most of
    what a simulated bus cost.
    """
    _die_with_parent()  # the launcher's death (which follows the driver's) kills us
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the driver's: it stops us
    ctl = socket.socket(fileno=ctl_fd)
    bus_sock = socket.socket(fileno=bus_fd)
    data = ctl.recv(_CTL_MAX)
    if not data:
        return 0
    kind, channel, motors, initial, spec, silent, placement = pickle.loads(data)
    assert kind == "setup"
    info = _place(placement)
    ch = SimulatedChannel(channel, motors, initial, spec)
    for row in silent:
        ch.motors[row].silent = True
    ctl.sendall(pickle.dumps(("ok", info)))
    poll = select.poll()
    poll.register(bus_fd, select.POLLIN)
    poll.register(ctl_fd, select.POLLIN)
    buf = bytearray(FRAME_SIZE * _BATCH_MAX)
    view = memoryview(buf)
    slots = [view[FRAME_SIZE * i:FRAME_SIZE * (i + 1)] for i in range(_BATCH_MAX)]
    recv_into, send = bus_sock.recv_into, bus_sock.send
    pack, unpack_from = FRAME.pack, FRAME.unpack_from
    dontwait = socket.MSG_DONTWAIT
    ch._last = time.perf_counter()
    plugged = True
    try:
        while True:
            events = poll.poll(50)
            n = 0
            for fd, _ in events:
                if fd == ctl_fd:
                    data = ctl.recv(_CTL_MAX)
                    if not data:
                        return 0
                    try:  # one thread here: the motor methods take the channel's lock
                        answer = ("ok", _control(ch, pickle.loads(data)))
                    except ValueError as exc:
                        answer = ("value_error", str(exc))
                    ctl.sendall(pickle.dumps(answer))
                elif fd == bus_fd and plugged:
                    try:
                        while n < _BATCH_MAX:
                            if not recv_into(slots[n], FRAME_SIZE, dontwait):
                                raise ConnectionResetError("end of file")
                            n += 1
                    except BlockingIOError:
                        pass
                    except OSError:
                        # The driver closed the bus: unplugged. Stay to tell the driver
                        # how the motors were left; the control socket's end exits.
                        plugged = False
                        poll.unregister(bus_fd)
            frames = []
            for i in range(n):
                can_id, length, payload = unpack_from(buf, FRAME_SIZE * i)
                frames.append((can_id, payload if length >= 8 else payload[:length]))
            replies = ch.exchange(frames, time.perf_counter())
            if not plugged:
                continue
            for reply_id, payload in replies:
                try:
                    send(pack(reply_id, len(payload), payload), dontwait)
                except BlockingIOError:
                    continue  # the driver's buffer is full: this reply is lost, as on a bus
                except OSError:
                    break  # the driver closed the bus: the next read sees its end
    except (OSError, BrokenPipeError):
        return 0  # the driver is gone
    finally:
        with contextlib.suppress(OSError):
            bus_sock.close()


def main(argv: list[str]) -> int:
    """``python -m bar.hardware.mit._firmware BUS_FD CTL_FD [BUS_FD CTL_FD ...]``.

    The launcher forks one child per pair; each serves its bus. The launcher exits once
    every child has.
    """
    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    fds = [int(a) for a in argv]
    pairs = list(zip(fds[::2], fds[1::2], strict=True))
    children: list[int] = []
    for bus_fd, ctl_fd in pairs:
        pid = os.fork()
        if pid == 0:
            for fd in fds:
                if fd not in (bus_fd, ctl_fd):
                    os.close(fd)
            code = 1
            try:
                code = serve(bus_fd, ctl_fd)
            finally:
                os._exit(code)
        children.append(pid)
    for fd in fds:
        os.close(fd)
    for pid in children:
        with contextlib.suppress(ChildProcessError):
            os.waitpid(pid, 0)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
