"""The generated keyboard: real key geometry, keys that spring back and stop, key states."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from bar.hardware.piano_keyboard import (
    BLACK_HEIGHT,
    KEY_TRAVEL,
    WHITE_PITCH,
    KeyboardLayout,
    is_black,
    keyboard_mjcf,
)
from bar.hardware.piano_sensor import KeyboardSensor
from bar.msgs import JointState
from bar.runtime import ControlLoop, build_stack
from bar.runtime.piano_session import PianoSession
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[3]
PIANO = ROOT / "configs" / "bar_lite_piano.yaml"


def test_two_octaves_have_fifteen_white_and_ten_black_keys_at_piano_pitch() -> None:
    layout = KeyboardLayout(first_note=48, last_note=72)
    white = [k for k in layout.keys if not k.black]
    black = [k for k in layout.keys if k.black]
    assert (len(white), len(black)) == (15, 10)
    ys = sorted((k.centre_y for k in white), reverse=True)
    assert np.allclose(-np.diff(ys), WHITE_PITCH)
    assert ys[0] - ys[7] == pytest.approx(0.1645)  # an octave of white keys: 164.5 mm
    assert layout.key(60).centre_y == pytest.approx(0.0)  # middle C in front of the robot
    for k in black:  # between its two white neighbours, raised, shorter
        left, right = layout.key(k.note - 1), layout.key(k.note + 1)
        assert right.centre_y < k.centre_y < left.centre_y
        assert k.top_z == pytest.approx(layout.top_z + BLACK_HEIGHT)
        assert k.length < left.length
    assert is_black(61) and not is_black(60)


def test_a_keyboard_must_start_and_end_on_white_keys() -> None:
    with pytest.raises(ValueError, match="white keys"):
        KeyboardLayout(first_note=49, last_note=72)


def _keyboard_alone() -> tuple[mujoco.MjModel, mujoco.MjData]:
    xml = ("<mujoco><compiler angle='radian'/><option timestep='0.001'/>"
           f"{keyboard_mjcf(KeyboardLayout())}</mujoco>")
    model = mujoco.MjModel.from_xml_string(xml)
    return model, mujoco.MjData(model)


def test_a_pressed_key_stops_at_its_travel_and_springs_back_when_released() -> None:
    model, data = _keyboard_alone()
    sensor = KeyboardSensor(model, data)
    assert sensor.notes == list(range(48, 73))
    body = model.body("key_64").id
    front = model.body_pos[body].copy()
    front[0] -= 0.14  # near the key's front edge
    for _ in range(500):
        data.xfrc_applied[:] = 0
        mujoco.mj_applyFT(model, data, np.array([0, 0, -20.0]), np.zeros(3), front, body,
                          data.qfrc_applied)
        mujoco.mj_step(model, data)
    data.qfrc_applied[:] = 0
    depth = sensor.read().copy()
    assert depth[64 - 48] == pytest.approx(1.0, abs=0.02)  # on its stop
    travel = model.jnt_range[model.joint("key_64").id][1] * 0.150
    assert travel == pytest.approx(KEY_TRAVEL, abs=1e-6)
    assert sensor.pressed() == [64]
    for _ in range(500):
        mujoco.mj_step(model, data)
    assert sensor.read()[64 - 48] < 0.05
    assert sensor.pressed() == []


def test_bar_lite_at_the_piano_keeps_its_23_joints_and_publishes_key_states_at_the_policy_rate(
) -> None:
    report = validate_path(PIANO)
    assert report.loaded is not None and report.chart is not None, report.problems
    loop = ControlLoop(build_stack(report.loaded, chart=report.chart))
    hw = loop.stack.hardware
    assert len(hw.state.position) == 23  # type: ignore[attr-defined]
    assert not any(n.startswith("key_") for n in report.loaded.robot.joint_names)
    got: list[JointState] = []
    loop.stack.bus.subscribe("/piano/key_states", got.append)
    session = PianoSession.attach(loop)
    assert session is not None and session.policy_dt == pytest.approx(0.02)
    loop.start()
    loop.run_for(1.0)
    assert 49 <= len(got) <= 51  # 50 Hz: the piano player's policy_dt
    assert got[0].name[0] == "key_48" and len(got[0].name) == 25
    assert all(0.0 <= v <= 1.0 for m in got for v in m.position)


@pytest.mark.parametrize("script", ["build_piano_scene.py", "build_piano_player.py"])
def test_the_shipped_piano_files_are_what_the_scripts_build(script: str) -> None:
    result = subprocess.run([sys.executable, f"scripts/{script}", "--check"], cwd=ROOT,
                            capture_output=True, text=True, timeout=600,
                            env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert result.returncode == 0, result.stdout + result.stderr
    assert "differs" not in result.stdout
