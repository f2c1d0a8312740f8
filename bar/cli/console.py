"""What a running command tells its user, written so that the output can never stop the robot.

``bar run`` and ``bar sim`` print from the control thread (transitions as they happen, the
progress bar). A plain ``print`` there blocks while a pipe is full (``bar run | less``,
paused) and raises when stdout is closed (``bar run | head``) or full (``> /dev/full``) —
and an exception in the control thread ends the run. A :class:`Console` instead hands
each line to a writer thread through a bounded :class:`collections.deque`: ``say`` never
blocks and never raises. The writer uses ``os.write`` on the file descriptor (no Python
buffer whose lock a stuck writer could hold at exit); the first write that fails (EPIPE,
ENOSPC, ...) is remembered in :attr:`Console.failed` and everything after it is counted
in :attr:`Console.lost` and dropped, as are lines beyond the capacity while the stream is
slow. :meth:`Console.close` waits a bounded time for the lines still queued.

:class:`ConsoleLogHandler` sends log records the same way, so a failing or blocked stderr
is not a control failure either (and ``logging.raiseExceptions`` is off: a logging error
never prints a traceback).
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
from collections import deque
from collections.abc import Iterator
from typing import IO

CAPACITY = 10_000
CLOSE_TIMEOUT_S = 2.0


class Console:
    """Lines for one file descriptor, written by a daemon thread.

    ``fd`` may also be a text stream without a file descriptor (pytest's captured
    ``sys.stdout``): it is then written with ``write`` and ``flush``.
    """

    def __init__(self, fd: int | IO[str], capacity: int = CAPACITY) -> None:
        self.fd = fd
        self.capacity = capacity
        self.failed = ""
        """Why the first failed write failed (``Broken pipe``, ...); '' while all is well."""
        self.lost = 0
        """Lines not written: after a failure, or beyond ``capacity`` while the stream was slow."""
        self._lines: deque[str] = deque()
        self._wake = threading.Event()
        self._closing = False
        self._thread = threading.Thread(target=self._run, name=f"bar-console-{fd}",
                                        daemon=True)
        self._thread.start()

    def say(self, text: str, end: str = "\n") -> None:
        """Queue ``text + end``; never blocks, never raises."""
        self.note(text + end)
        self._wake.set()

    def note(self, text: str) -> None:
        """Queue ``text`` as it is, without waking the writer (it looks within 50 ms).

        Safe from a signal handler: a deque append takes no lock that the interrupted code
        could be holding.
        """
        if len(self._lines) >= self.capacity:
            self.lost += 1
            return
        self._lines.append(text)

    def _run(self) -> None:
        while True:
            self._wake.wait(0.05)
            self._wake.clear()
            while self._lines:
                self._write(self._lines.popleft())
            if self._closing and not self._lines:
                return

    def _write(self, text: str) -> None:
        if self.failed:
            self.lost += 1
            return
        try:
            if not isinstance(self.fd, int):
                self.fd.write(text)
                self.fd.flush()
                return
            data = text.encode(errors="replace")
            while data:
                data = data[os.write(self.fd, data):]
        except (OSError, ValueError) as exc:  # ValueError: the stream was closed
            self.failed = getattr(exc, "strerror", None) or str(exc) or type(exc).__name__
            self.lost += 1

    def close(self, timeout: float = CLOSE_TIMEOUT_S) -> bool:
        """Write what is queued, for at most ``timeout`` s; True when all of it was handled."""
        self._closing = True
        self._wake.set()
        self._thread.join(timeout)
        drained = not self._thread.is_alive()
        if not drained:
            self.lost += len(self._lines)
        return drained

    def trouble(self, name: str) -> str:
        """One line saying what was lost, or '' when nothing was."""
        if not self.failed and not self.lost:
            return ""
        why = f" ({self.failed})" if self.failed else " (the stream was too slow)"
        return f"{name}: {self.lost} lines not written{why}"


def console_for(stream: IO[str]) -> Console:
    """A Console on ``stream``'s file descriptor, or on the stream itself if it has none."""
    with contextlib.suppress(OSError, ValueError):
        stream.flush()  # what was printed before comes first
    try:
        fd = stream.fileno()
    except (OSError, ValueError, AttributeError):
        return Console(stream)
    return Console(fd)


class ConsoleLogHandler(logging.Handler):
    """A logging handler that formats in the caller's thread and writes through a Console."""

    def __init__(self, console: Console) -> None:
        super().__init__()
        self.console = console

    def emit(self, record: logging.LogRecord) -> None:
        """Queue the formatted record (a formatting error is dropped, not raised)."""
        try:
            self.console.say(self.format(record))
        except Exception:  # a log record that cannot be formatted is not a control failure
            self.console.lost += 1


@contextlib.contextmanager
def log_to(console: Console) -> Iterator[None]:
    """Inside: the root logger writes through ``console`` only (its level unchanged)."""
    root = logging.getLogger()
    handler = ConsoleLogHandler(console)
    handler.setFormatter(logging.Formatter("%(levelname)s %(name)s: %(message)s"))
    saved = root.handlers[:]
    root.handlers[:] = [handler]
    try:
        yield
    finally:
        root.handlers[:] = saved
