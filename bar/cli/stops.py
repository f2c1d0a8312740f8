"""How the ``bar`` command stops on a signal. Standard library only: imported first.

:data:`STOPS` is installed at the top of :mod:`bar.cli.main`, before anything heavy is
imported, for SIGINT, SIGTERM and SIGHUP. From then on a signal ends the command with
``128 + signal`` (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP) and never with a traceback, in one
of three ways, depending on where the command is:

* **early** (imports, before :func:`bar.cli.main.main` is running): nothing needs undoing,
  so the process leaves at once with that status;
* **immediate** (reading files, building the stack — nothing is moving, nothing is being
  written): the handler raises :class:`SignalExit`, and ``main`` turns it into one line
  and the status;
* **cooperative** (inside :meth:`Stops.cooperative`: motors may be on, a recording is
  open, a runner process is up): the handler only records the signal; the running code
  polls :meth:`Stops.requested`, ends its loop at the next tick and shuts down in order.
  A second signal while shutting down is *deferred*: noted, and acted on only once the
  code that must finish (motors out of motor mode, files closed) has finished — see
  :meth:`Stops.act_on_second`.

A handler never takes a lock and never writes to a stream that may block: a signal can
land anywhere, including inside the code that holds the lock.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType

HANDLED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
PARENT_ENV = "BAR_PARENT_PID"
"""Set by a bar process for a bar child (the policy runner of ``bar sim``): the child
ends (SIGTERM) when that parent is gone, however it went."""
PR_SET_PDEATHSIG = 1


class SignalExit(BaseException):
    """A signal in immediate mode; a BaseException, so ``except Exception`` lets it by.

    Raised for SIGINT too rather than KeyboardInterrupt: CPython turns a KeyboardInterrupt
    that passed through an extension module's import (pybind11 runs Python code there)
    into death by SIGINT at exit, even once caught, and the status would be lost.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def exit_code(signum: int) -> int:
    """The shell's status for a command ended by ``signum``: 128 + its number."""
    return 128 + int(signum)


def signal_name(signum: int) -> str:
    """``SIGINT`` and so on."""
    return signal.Signals(signum).name


def exception_for(signum: int) -> SignalExit:
    """What immediate mode raises for ``signum``."""
    return SignalExit(signum)


class Stops:
    """The command's signal state: which signals came, and what they may interrupt."""

    def __init__(self) -> None:
        self.received: list[int] = []
        self.early = True
        self._cooperative = 0
        self._deferred_note: Callable[[str], None] | None = None
        self._shielding = ""

    def install(self) -> None:
        """Handle SIGINT, SIGTERM and SIGHUP from now on (main thread only)."""
        if threading.current_thread() is not threading.main_thread():
            return
        for sig in HANDLED:
            signal.signal(sig, self._handle)

    def _handle(self, signum: int, _frame: FrameType | None) -> None:
        self.received.append(signum)
        if self.early:  # during imports: nothing to undo, nothing written yet; no message
            os._exit(exit_code(signum))  # either (stderr may be a full pipe: never block here)
        if not self._cooperative:
            raise exception_for(signum)
        if len(self.received) > 1 and self._deferred_note is not None:
            what = self._shielding or "the run stops in order"
            # deque.append only (see bar.cli.console): safe wherever the signal landed
            self._deferred_note(f"{signal_name(signum)}: already stopping; deferred until "
                                f"{what}")

    def requested(self) -> bool:
        """True once any handled signal has come."""
        return bool(self.received)

    @property
    def first(self) -> int | None:
        """The first signal received, if any."""
        return self.received[0] if self.received else None

    def reason(self) -> str:
        """``interrupted`` for Ctrl-C, ``terminated (143)`` for SIGTERM, '' with none."""
        first = self.first
        if first is None:
            return ""
        return "interrupted" if first == signal.SIGINT else f"terminated ({exit_code(first)})"

    @contextmanager
    def cooperative(self, note: Callable[[str], None] | None = None,
                    shielding: str = "") -> Iterator[None]:
        """Inside: signals are only recorded; ``note`` says when one is deferred.

        ``shielding`` names what a deferred signal waits for in that note ("the motors
        have left motor mode").
        """
        previous = (self._deferred_note, self._shielding)
        self._cooperative += 1
        self._deferred_note = note or previous[0]
        self._shielding = shielding or previous[1]
        try:
            yield
        finally:
            self._cooperative -= 1
            self._deferred_note, self._shielding = previous

    def act_on_second(self) -> None:
        """After the part a second signal must not cut short: act on it now, if it came.

        Raises the first signal's exception, so the command ends at once with its status.
        """
        if len(self.received) > 1:
            raise exception_for(self.received[0])

    def reset(self) -> None:
        """Forget the signals received (for a command run in-process, as the tests do)."""
        self.received.clear()


STOPS = Stops()


def die_with_parent() -> None:
    """In a child started by a bar process: end (SIGTERM) as soon as that parent is gone.

    Linux: PR_SET_PDEATHSIG, then a check that the parent did not die before it was set;
    elsewhere a thread that watches the parent id. Nothing when not started by bar.
    """
    parent = os.environ.pop(PARENT_ENV, "")
    if not parent.isdigit():
        return
    watched = int(parent)
    armed = False
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            armed = libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
    if os.getppid() != watched:  # the parent went before the death signal was armed
        os._exit(exit_code(signal.SIGTERM))
    if armed:
        return

    def watch() -> None:
        stop = threading.Event()
        while not stop.wait(0.2):
            if os.getppid() != watched:
                os.kill(os.getpid(), signal.SIGTERM)
                return

    threading.Thread(target=watch, name="bar-parent-watch", daemon=True).start()
