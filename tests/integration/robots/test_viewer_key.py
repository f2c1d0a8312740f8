"""The viewer's key 9 releases the support, as ``T:release`` does, and the summary says when.

The viewer cannot open a window here (no display); what is tested is what it would call:
:class:`bar.cli.viewer_keys.ViewerKeys`, given the key code on a thread of its own as
MuJoCo's viewer does, reaching the real support of a real floating simulation.
"""

from __future__ import annotations

import shutil
import threading
from pathlib import Path

import pytest
from robot_models import ROOT

from bar.cli.viewer_keys import RELEASE_KEY, ViewerKeys
from bar.runtime import ControlLoop, build_stack
from bar.runtime.script import parse_script
from bar.runtime.session import run_session
from bar.validation import load_validated

PRESS_AT_S = 2.0


def _floating_bar_lite(tmp_path: Path) -> Path:
    for folder in ("configs", "statecharts"):
        shutil.copytree(ROOT / folder, tmp_path / folder)
    robot = tmp_path / "configs" / "bar_lite.yaml"
    robot.write_text(robot.read_text().replace("base: fixed ", "base: floating "))
    return robot


def _run_pressing(robot: Path, *keycodes: int) -> tuple[ViewerKeys, dict[str, object]]:
    """bar sim's loop with the viewer's keys hooked as ``bar sim --viewer`` hooks them;
    the keys pressed at 2 s from another thread, as the viewer's own thread would."""
    report = load_validated(robot)
    stack = build_stack(report.loaded, chart=report.chart)
    loop = ControlLoop(stack)
    keys = ViewerKeys(stack.hardware)
    loop.after_write.append(keys.after_write)
    pressed: list[float] = []

    def viewer_thread_presses(t: float) -> None:
        if t >= PRESS_AT_S and not pressed:
            for code in keycodes:
                thread = threading.Thread(target=keys, args=(code,))
                thread.start()
                thread.join()
            pressed.append(t)

    loop.before_update.append(viewer_thread_presses)
    run_session(loop, parse_script("0.3:damp,0.6:load,2.0:expect_fall,2.6:quit"))
    base = stack.hardware.base_summary()
    assert base is not None
    return keys, base


def test_key_9_in_the_viewer_releases_the_support_and_the_summary_says_when(
    tmp_path: Path,
) -> None:
    keys, base = _run_pressing(_floating_bar_lite(tmp_path), RELEASE_KEY)
    assert ord("9") == RELEASE_KEY
    # Released on the tick after the press: the control period is 2 ms.
    assert base["support_released_at_s"] == pytest.approx(PRESS_AT_S, abs=0.005)
    assert base["support_released_by"] == "viewer key 9"
    assert keys.messages == ["support released (viewer key 9)"]


def test_other_keys_leave_the_support_alone(tmp_path: Path) -> None:
    # R, space and 0 are the viewer's own (reflection, pause, geom group 0).
    keys, base = _run_pressing(_floating_bar_lite(tmp_path), ord("R"), ord(" "), ord("0"))
    assert base["support_released_at_s"] is None and keys.messages == []
