"""The recording's writer process, from the command's side: start it, feed it, finish it.

:class:`WriterProcess` starts ``python -m bar.record._writer_main`` (as bar starts its
simulated firmware: a plain interpreter running one of bar's modules, handed descriptors,
not a :mod:`multiprocessing` child — a spawned child would re-import the command's main
module, ``bar.cli.main``, signal handlers and all) and gives it three descriptors: the
recording file, already opened here (so a path that cannot be written is an error before
the run, as it always was), the shared :class:`~bar.record.ring.Ring`, and one end of a
socket pair wrapped in a :class:`multiprocessing.connection.Connection`.

The control thread fills ring slots itself (the recorder does: no system call, no
allocation); everything else (the setup with the pickled MuJoCo model,
joint names, the rare messages) it appends to a queue that a feeder thread here pickles and
sends, and when the queue holds :data:`QUEUE_LIMIT` items it drops instead. The feeder also
watches the child: if it exits before it was told to close, or says the file failed (a full
disk), :attr:`WriterProcess.error` says why, and the recorder stops sending.

The child is started with ``posix_spawn`` in a session of its own (a terminal's Ctrl-C goes
to the command only, which closes the recording in order) and under ``SCHED_OTHER``: it
never inherits the control loop's real-time priority, and it moves off the loop's CPUs
when the loop is pinned. :meth:`close` always reaps it; a child that does not finish the
file in :data:`CLOSE_TIMEOUT_S` is killed. If the command itself is killed, the child
sees end of file on its connection, finishes the file and exits.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import signal
import socket
import sys
import threading
import time
from collections import deque
from multiprocessing.connection import Connection
from pathlib import Path
from typing import IO, Any

from bar.record.ring import Ring

QUEUE_LIMIT = 20_000
"""Rare messages waiting for the feeder thread before new ones are dropped."""
FEED_EVERY_S = 0.02
"""How often the feeder thread sends what is queued and looks at the child."""
CLOSE_TIMEOUT_S = 120.0
"""How long the child may take to write what is left and finish the file."""


class WriterProcess:
    """The writer process of one recording (see the module's notes).

    ``stream`` is the open recording file (closed here once the child has it); ``setup``
    the child's first message; the ring has ``slots`` rows of ``width`` numbers.
    """

    def __init__(self, stream: IO[bytes], path: Path, setup: dict[str, Any], slots: int,
                 width: int) -> None:
        self.path = path
        self.error = ""
        """Why the recording failed ('' while all is well): set by the feeder thread."""
        self.result: dict[str, Any] | None = None
        """The child's final counts (``messages``, ``counts``, ``error``), after close."""
        self.ring = Ring.create(slots, width)
        ours, theirs = socket.socketpair()
        try:
            self.pid = _spawn(theirs.fileno(), self.ring.fd, stream.fileno(), slots)
        except OSError as exc:
            for closing in (ours, theirs, stream):
                closing.close()
            self.ring.close()
            raise OSError(exc.errno, f"cannot start the recording's writer process: "
                                     f"{exc.strerror or exc}") from None
        theirs.close()
        stream.close()
        self.conn = Connection(ours.detach())
        self._status: int | None = None
        self._reap_lock = threading.Lock()
        self._queue: deque[Any] = deque([("setup", setup)])
        self._closing = False
        self._closed = False
        self._wake = threading.Event()
        self._thread = threading.Thread(target=self._feed, name="bar-record-feed", daemon=True)
        self._thread.start()

    # ------------------------------------------------------------ control thread
    def send(self, item: tuple[Any, ...]) -> bool:
        """Queue ``item`` for the child; False (dropped) when the queue is full or the
        child is gone. Never waits."""
        if self.error or self._closing or len(self._queue) >= QUEUE_LIMIT:
            return False
        self._queue.append(item)
        return True

    # ------------------------------------------------------------ feeder thread
    def _feed(self) -> None:
        while True:
            closing = self._closing
            try:
                while self._queue:
                    item = self._queue.popleft()
                    try:
                        self.conn.send(item)
                    except (pickle.PicklingError, TypeError, AttributeError):
                        continue  # a message that cannot be pickled is left out
                while self.conn.poll():
                    self._answer(self.conn.recv())
            except (OSError, EOFError):
                self._lost()
                return
            if self.result is None and self._exited():
                self._lost()
                return
            if closing or self.error:
                return
            self._wake.wait(FEED_EVERY_S)

    def _answer(self, answer: tuple[str, Any]) -> None:
        kind, value = answer
        if kind == "error" and not self.error:
            self.error = str(value)
        elif kind == "done":
            self.result = dict(value)
            if value.get("error") and not self.error:
                self.error = str(value["error"])

    def _exited(self) -> bool:
        """Whether the child has ended (reaped here, once)."""
        with self._reap_lock:
            if self._status is None:
                try:
                    pid, status = os.waitpid(self.pid, os.WNOHANG)
                except ChildProcessError:
                    pid, status = self.pid, 0
                if pid:
                    self._status = status
            return self._status is not None

    def _lost(self) -> None:
        """The child went before it finished: say how."""
        if self.error or self.result is not None:
            return
        deadline = time.monotonic() + 5.0
        while not self._exited() and time.monotonic() < deadline:
            time.sleep(0.01)
        status = self._status
        if status is not None and os.WIFSIGNALED(status):
            how = f"was killed by {signal.Signals(os.WTERMSIG(status)).name}"
        elif status is not None:
            how = f"ended with status {os.WEXITSTATUS(status)}"
        else:
            how = "stopped answering"
        self.error = (f"cannot write the recording {self.path}: its writer process {how}; "
                      "the file is not finished")

    # ------------------------------------------------------------------ close
    @property
    def alive(self) -> bool:
        """Whether the child is running."""
        return not self._exited()

    def close(self, timeout: float = CLOSE_TIMEOUT_S) -> None:
        """Send what is queued, tell the child to finish the file, wait for its counts and
        reap it (killed if it does not finish in ``timeout``). Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        self._closing = True
        self._wake.set()
        self._thread.join(timeout)
        if self._thread.is_alive():  # stuck sending to a child that does not read
            self._kill()
            self._thread.join(10.0)
        if not self.error:
            try:
                self.conn.send(("close",))
                deadline = time.monotonic() + timeout
                while self.result is None and not self.error:
                    left = deadline - time.monotonic()
                    if left <= 0 or not self.conn.poll(left):
                        break
                    self._answer(self.conn.recv())
            except (OSError, EOFError):
                self._lost()
            if self.result is None and not self.error:
                self.error = (f"cannot write the recording {self.path}: its writer process "
                              f"did not finish the file within {timeout:g} s")
        self._reap(10.0)
        with contextlib.suppress(OSError):
            self.conn.close()
        self.ring.close()

    def _kill(self) -> None:
        if not self._exited():
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, signal.SIGKILL)

    def _reap(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while not self._exited():
            if time.monotonic() >= deadline:
                self._kill()
                deadline = time.monotonic() + timeout
            time.sleep(0.01)


def _spawn(conn_fd: int, ring_fd: int, stream_fd: int, slots: int) -> int:
    """posix_spawn the child with the three descriptors; its pid."""
    fds = [conn_fd, ring_fd, stream_fd]
    # dup2 onto numbers none of them has: that clears close-on-exec on the copies only, so
    # no other child started meanwhile inherits them.
    first = max(fds) + 1
    targets = list(range(first, first + len(fds)))
    actions: list[tuple[Any, ...]] = [(os.POSIX_SPAWN_DUP2, fd, to)
                                      for fd, to in zip(fds, targets, strict=True)]
    actions += [(os.POSIX_SPAWN_OPEN, 0, os.devnull, os.O_RDONLY, 0),
                (os.POSIX_SPAWN_OPEN, 1, os.devnull, os.O_WRONLY, 0)]
    root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ)
    env["PYTHONPATH"] = root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH")
                                else "")
    argv = [sys.executable, "-m", "bar.record._writer_main", *map(str, targets), str(slots)]
    try:
        return os.posix_spawn(sys.executable, argv, env, file_actions=actions, setsid=True,
                              scheduler=(os.SCHED_OTHER, os.sched_param(0)))
    except PermissionError:  # no leave to set the policy: the child resets what it inherited
        return os.posix_spawn(sys.executable, argv, env, file_actions=actions, setsid=True)


def loop_cpus_to_avoid() -> list[int]:
    """The CPUs the control loop is pinned to, when others exist (the child avoids them)."""
    try:
        cpus = set(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return []
    every = set(range(os.cpu_count() or 1))
    return sorted(cpus) if cpus != every and every - cpus else []
