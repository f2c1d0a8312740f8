"""Terminal keys → intents, through a real pseudo-terminal."""

from __future__ import annotations

import os
import pty
import termios
import time
from typing import Any

import pytest

from bar.input.keyboard import KeyboardIntents, KeyboardUnavailable, help_line, intents_of
from bar.modes.mode_manager import TriggerResult
from bar.transport import Bus


def test_keys_map_to_intents() -> None:
    assert intents_of("dLrm q?x") == ["damp", "load", "start_remote", "start_locomotion",
                                       "damp", "quit"]
    assert help_line().startswith("d damp, space damp, l load")


def test_keys_typed_in_a_terminal_call_the_trigger_services() -> None:
    bus = Bus()
    calls: list[str] = []
    for intent in ("damp", "load", "quit"):
        def serve(_req: Any, intent: str = intent) -> TriggerResult:
            calls.append(intent)
            return TriggerResult(True, f"{intent}: ok")
        bus.advertise(f"/bar/mode/{intent}", serve)
    master, slave = pty.openpty()
    said: list[str] = []
    kb = KeyboardIntents(bus, fd=slave, say=said.append)
    before = termios.tcgetattr(slave)
    kb.start()
    try:
        assert not termios.tcgetattr(slave)[3] & termios.ECHO  # cbreak: no echo
        os.write(master, b"dlxr q")
        deadline = time.monotonic() + 30  # a bound on waiting, not on speed
        while len(said) < 4 and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        kb.stop()
        restored = termios.tcgetattr(slave)
        os.close(master)
    assert restored == before
    assert calls == ["damp", "load", "damp", "quit"]
    assert said[0] == "key: damp: damp: ok"
    assert any("no service '/bar/mode/start_remote'" in s for s in said)
    os.close(slave)


def test_a_pipe_is_not_a_terminal() -> None:
    r, w = os.pipe()
    try:
        with pytest.raises(KeyboardUnavailable, match="needs a terminal"):
            KeyboardIntents(Bus(), fd=r).start()
    finally:
        os.close(r)
        os.close(w)
