"""Terminal keys → operator intents, a fallback for the gamepad (simulation, bench tests).

=====  ==================
key    intent
=====  ==================
d      damp (also: space)
l      load
r      start_remote
m      start_locomotion
q      quit
=====  ==================

Keys are read one at a time from a terminal put in cbreak mode (no echo, no Enter
needed; Ctrl-C still interrupts), in a thread, and sent through the trigger services
``/bar/mode/<intent>`` exactly as ``bar mode INTENT`` or a gamepad would; the answer
(done, or refused and why) is printed. The terminal is restored on stop and at exit.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import select
import sys
import termios
import threading
import tty
from collections.abc import Callable
from typing import Any

from bar.errors import BarError
from bar.topics import mode_trigger
from bar.transport import Bus

KEYS: dict[str, str] = {
    "d": "damp", " ": "damp", "l": "load", "r": "start_remote", "m": "start_locomotion",
    "q": "quit",
}
"""Key → intent."""


class KeyboardUnavailable(BarError):
    """Keyboard intents need a terminal on stdin."""


def intents_of(text: str, keys: dict[str, str] | None = None) -> list[str]:
    """The intents typed in ``text`` (case-insensitive; other keys are ignored)."""
    keys = KEYS if keys is None else keys
    return [keys[c] for c in text.lower() if c in keys]


def help_line(keys: dict[str, str] | None = None) -> str:
    """``d damp, l load, ...`` for the banner."""
    keys = KEYS if keys is None else keys
    return ", ".join(f"{'space' if k == ' ' else k} {v}" for k, v in keys.items())


class KeyboardIntents:
    """Reads keys from a terminal and calls the trigger services."""

    def __init__(
        self,
        bus: Bus,
        fd: int | None = None,
        keys: dict[str, str] | None = None,
        say: Callable[[str], None] | None = None,
    ) -> None:
        self.bus = bus
        self.fd = sys.stdin.fileno() if fd is None else fd
        self.keys = KEYS if keys is None else keys
        self.say = say or (lambda line: print(line, flush=True))
        self.results: list[tuple[str, bool, str]] = []
        self._saved: list[Any] | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def check(self) -> None:
        """Raise :class:`KeyboardUnavailable` unless the descriptor is a terminal."""
        if not os.isatty(self.fd):
            raise KeyboardUnavailable("--keyboard needs a terminal on stdin, and stdin is not "
                                      "one; use --script, or the gamepad")

    def start(self) -> None:
        """Put the terminal in cbreak mode and start reading keys."""
        self.check()
        self._saved = termios.tcgetattr(self.fd)
        tty.setcbreak(self.fd)
        atexit.register(self.restore)
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="keyboard", daemon=True)
        self._thread.start()

    def restore(self) -> None:
        """Give the terminal back as it was (idempotent)."""
        if self._saved is not None:
            with contextlib.suppress(termios.error):
                termios.tcsetattr(self.fd, termios.TCSADRAIN, self._saved)
            self._saved = None
        atexit.unregister(self.restore)

    def stop(self) -> None:
        """Stop reading and restore the terminal."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        self.restore()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                ready, _, _ = select.select([self.fd], [], [], 0.1)
                if not ready:
                    continue
                data = os.read(self.fd, 64)
            except OSError:
                return
            if not data:
                return
            for intent in intents_of(data.decode(errors="ignore"), self.keys):
                self.press(intent)

    def press(self, intent: str) -> None:
        """Send one intent through its trigger service and say what happened."""
        try:
            result = self.bus.call(mode_trigger(intent))
        except LookupError as exc:
            self.results.append((intent, False, str(exc)))
            self.say(f"key: {intent}: {exc}")
            return
        self.results.append((intent, bool(result.success), str(result.message)))
        self.say(f"key: {intent}: {result.message}")
