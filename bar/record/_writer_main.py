"""The recording's writer process: ``python -m bar.record._writer_main CONN RING FILE SLOTS``.

Started by :class:`bar.record.writer_process.WriterProcess` with three descriptors: the
control connection (a socket pair: the setup, the rare messages and names, ``close``; back:
an error, then the final counts), the shared ring (:mod:`bar.record.ring`) and the open
recording file. It owns the file: it encodes and writes everything
(:class:`bar.record.file.RecordingFile`), and finishes the file when told to close, when
the connection reaches end of file (the command is gone, however it went) or on SIGTERM.

It ignores SIGINT: it runs in a session of its own, so a terminal's Ctrl-C never reaches
it, and the command, which handles it, tells it to close once the loop has stopped.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from multiprocessing.connection import Connection
from typing import Any

POLL_S = 0.01
"""How often the ring is read when nothing comes on the connection."""
NICE = 10
"""The writer's niceness: on shared CPUs the control loop (and the physics) go first; the
ring (and, in ``bar sim``, waiting for a free row) absorbs the difference."""
NAMES_WAIT_S = 10.0
"""How long a row may wait for its joint names (sent on the connection, just before)."""


class _Writer:
    def __init__(self, conn: Connection, ring_fd: int, stream_fd: int, slots: int) -> None:
        from bar.record.file import RecordingFile
        from bar.record.records import Layout
        from bar.record.ring import Ring

        self.conn = conn
        kind, setup = conn.recv()
        assert kind == "setup", kind
        _place(setup.get("avoid_cpus", []))
        self.layout = Layout(setup["topics"], setup["joints"], setup["bodies"])
        self.ring = Ring.attach(ring_fd, slots, self.layout.width)
        self.joint_names: list[str] = setup["joint_names"]
        self.names: dict[int, list[str]] = {}
        self.closing = False
        self.file = RecordingFile(os.fdopen(stream_fd, "wb"), setup["path"], setup["epoch_ns"],
                                  setup["metadata"], model=setup["model"],
                                  scene_t=setup["scene_t"], cdr=setup["cdr"],
                                  scene=setup["scene"], fast_cdr=setup.get("fast_cdr", True))
        self._reported = ""
        self._report()

    def _report(self) -> None:
        """Tell the command at once when the file failed (it stops sending)."""
        if self.file.error and not self._reported:
            self._reported = self.file.error
            self._send(("error", self.file.error))

    def _send(self, what: Any) -> None:
        try:
            self.conn.send(what)
        except OSError:
            self.closing = True

    def handle(self, item: tuple[Any, ...]) -> None:
        kind = item[0]
        if kind == "msg":
            _, code, t, msg, imu_tf = item
            self.file.message(self.layout.topics[code], t, msg, imu_tf=imu_tf)
        elif kind == "names":
            self.names[item[1]] = item[2]
        elif kind == "close":
            self.closing = True

    def receive(self, timeout: float) -> None:
        """Handle what the connection holds, waiting up to ``timeout`` for the first."""
        try:
            while not self.closing and self.conn.poll(timeout):
                self.handle(self.conn.recv())
                timeout = 0.0
        except (EOFError, OSError):  # the command is gone: finish the file and leave
            self.closing = True

    def drain(self) -> None:
        from bar.record.records import BODIES

        for row in self.ring.read():
            try:
                kind, topic, t, msg, aux = self.layout.decode(row, self.names,
                                                              self.joint_names)
            except KeyError:  # its names are on the connection, sent just before the row
                self._wait_for_names(int(row[4]))
                if int(row[4]) not in self.names:
                    continue
                kind, topic, t, msg, aux = self.layout.decode(row, self.names,
                                                              self.joint_names)
            if kind == BODIES:
                self.file.bodies(topic, t, *msg)
            else:
                self.file.message(topic, t, msg, imu_tf=bool(aux))
        self._report()

    def _wait_for_names(self, names_id: int) -> None:
        import time

        until = time.monotonic() + NAMES_WAIT_S
        while names_id not in self.names and not self.closing and time.monotonic() < until:
            self.receive(0.1)

    def run(self) -> None:
        while not self.closing and not _TERM:
            self.receive(POLL_S)
            self.drain()
        self.drain()  # what the loop wrote before it said close
        self.file.finish()
        self._send(("done", {"messages": self.file.messages, "counts": self.file.counts,
                             "error": self.file.error, "notes": self.file.notes}))


_TERM: list[int] = []


def _place(avoid: list[int]) -> None:
    """Off the control loop's CPUs when it is pinned and others exist."""
    if not avoid:
        return
    try:
        mine = set(os.sched_getaffinity(0)) - set(avoid)
        if mine:
            os.sched_setaffinity(0, mine)
    except (AttributeError, OSError):
        pass


def main(argv: list[str]) -> int:
    """Run the writer on the descriptors in ``argv``; 0 once the file is finished."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, lambda signum, _frame: _TERM.append(signum))
    try:  # never at the control loop's real-time priority (posix_spawn set it already)
        if os.sched_getscheduler(0) != os.SCHED_OTHER:
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (AttributeError, OSError):
        pass
    with contextlib.suppress(OSError):  # behind the control loop for a CPU, when they share
        os.nice(NICE)
    conn_fd, ring_fd, stream_fd, slots = (int(a) for a in argv)
    conn = Connection(conn_fd)
    try:
        writer = _Writer(conn, ring_fd, stream_fd, slots)
    except (EOFError, OSError):
        return 1
    writer.run()
    return 1 if writer.file.error else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
