"""The ``release`` script action (the simulated support of a floating base)."""

from __future__ import annotations

import pytest

from bar.runtime.script import ScriptError, ScriptEvent, parse_script


def test_release_is_a_script_action_at_its_time() -> None:
    events = parse_script("1.0:damp,5.0:release")
    assert events[1] == ScriptEvent(5.0, "release")
    assert str(events[1]) == "5:release"


def test_release_takes_no_argument() -> None:
    with pytest.raises(ScriptError, match="release"):
        parse_script("5.0:release:now")
