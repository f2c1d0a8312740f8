"""Fixtures of the MuJoCo simulation tests."""

from __future__ import annotations

import pytest
from sim_helpers import BAR_LITE

from bar.runtime import ControlLoop, build_stack
from bar.validation import validate_path


@pytest.fixture
def sim_loop() -> ControlLoop:
    """A started loop on bar_lite in MuJoCo."""
    report = validate_path(BAR_LITE)
    assert report.loaded is not None and report.chart is not None, report.problems
    loop = ControlLoop(build_stack(report.loaded, chart=report.chart))
    loop.start()
    return loop
