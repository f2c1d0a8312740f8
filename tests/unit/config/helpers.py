"""Helpers for the config tests: the shipped robot file, broken copies of it, and problems.

Broken configs are the shipped ``configs/bar_lite.yaml`` with one string replaced (each
replacement must match exactly once, so a change to the shipped file fails loudly here), or
small complete robot files. Expected line numbers are either literal (small files) or the
line holding a marker text in the written file.
"""

from __future__ import annotations

from pathlib import Path

from bar.config import check_file
from bar.errors import Problem

REPO = Path(__file__).resolve().parents[3]
BAR_LITE = REPO / "configs" / "bar_lite.yaml"
BAR_LITE_ROS2 = REPO / "configs" / "bar_lite_controllers.yaml"
ROS2_ROBOT = REPO / "tests" / "fixtures" / "configs" / "bar_lite_ros2.yaml"

JOINTS = [
    "left_hip_pitch", "left_hip_roll", "left_hip_yaw", "left_knee", "left_ankle_pitch",
    "left_ankle_roll",
    "right_hip_pitch", "right_hip_roll", "right_hip_yaw", "right_knee", "right_ankle_pitch",
    "right_ankle_roll",
    "waist_yaw",
    "left_shoulder_pitch", "left_shoulder_roll", "left_shoulder_yaw", "left_elbow",
    "left_wrist_roll",
    "right_shoulder_pitch", "right_shoulder_roll", "right_shoulder_yaw", "right_elbow",
    "right_wrist_roll",
]  # fmt: skip
"""bar_lite's joints in command order."""

SMALL_ROBOT = """\
robot:
  name: tiny
  stiffness_limit: 50.0
  joints:
    - {name: hip, position_limits: [-1.0, 1.0], velocity_limit: 10, effort_limit: 20}
    - {name: knee, position_limits: [0.0, 2.0], velocity_limit: 10, effort_limit: 20}
controller_manager:
  controllers:
    zero_torque_controller:
      type: bar/ZeroTorqueController
      params:
        joints: [hip, knee]
"""
"""A complete, valid two-joint robot file (12 lines)."""


def edit(text: str, old: str, new: str) -> str:
    """``text`` with the one occurrence of ``old`` replaced by ``new``."""
    count = text.count(old)
    assert count == 1, f"expected exactly one {old!r} in the config, found {count}"
    return text.replace(old, new)


def line_of(text: str, marker: str) -> int:
    """The 1-based line of the one line of ``text`` that holds ``marker``."""
    lines = [i for i, line in enumerate(text.splitlines(), start=1) if marker in line]
    assert len(lines) == 1, f"expected {marker!r} on exactly one line, found it on {lines}"
    return lines[0]


def column_of(text: str, marker: str) -> int:
    """The 1-based column where ``marker`` starts on its line."""
    line = text.splitlines()[line_of(text, marker) - 1]
    return line.index(marker) + 1


def problems_in(path: Path) -> list[Problem]:
    """Every problem :func:`check_file` finds in ``path`` (asserting none is unlocated)."""
    _, problems = check_file(path)
    for p in problems:
        assert p.location is not None, f"problem without a location: {p}"
    return problems


def only_problem(path: Path) -> Problem:
    """The single problem found in ``path``."""
    problems = problems_in(path)
    assert len(problems) == 1, "expected one problem, got:\n" + "\n".join(map(str, problems))
    return problems[0]


def line_after(text: str, start: str, marker: str) -> int:
    """The 1-based line of the first line holding ``marker`` after the line holding ``start``."""
    lines = text.splitlines()
    begin = line_of(text, start)
    for i in range(begin, len(lines)):
        if marker in lines[i]:
            return i + 1
    raise AssertionError(f"no {marker!r} after {start!r}")
