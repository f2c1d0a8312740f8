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


def test_expect_fall_is_a_script_action_at_its_time() -> None:
    events = parse_script("3.0:release,3.0:expect_fall")
    assert ScriptEvent(3.0, "expect_fall") in events
    assert "3:expect_fall" in [str(e) for e in events]


def test_expect_fall_takes_no_argument_and_is_listed_among_the_actions() -> None:
    with pytest.raises(ScriptError, match="expect_fall"):
        parse_script("3.0:expect_fall:soon")
    with pytest.raises(ScriptError, match="release, expect_fall or cmd_vel"):
        parse_script("3.0:fall")
