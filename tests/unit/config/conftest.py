"""Fixtures of the config tests (helpers are in :mod:`.helpers`)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from .helpers import BAR_LITE, BAR_LITE_ROS2


@pytest.fixture(scope="session")
def bar_lite_text() -> str:
    """The shipped robot file's text."""
    return BAR_LITE.read_text(encoding="utf-8")


@pytest.fixture(scope="session")
def ros2_text() -> str:
    """The shipped ROS 2 controller parameter file's text."""
    return BAR_LITE_ROS2.read_text(encoding="utf-8")


@pytest.fixture
def write(tmp_path: Path) -> Callable[..., Path]:
    """``write(text, name="robot.yaml")`` → the path of a file holding ``text`` in tmp_path."""

    def _write(text: str, name: str = "robot.yaml") -> Path:
        path = tmp_path / name
        path.write_text(text, encoding="utf-8")
        return path

    return _write
