"""The hardware's optional abilities are protocols: each backend says what it can do.

Each backend is built from a shipped robot file (MuJoCo from bar_lite.yaml, mit_can on
python-can's virtual interface from bar_lite_can.yaml, mock from bar_lite's joints) and
checked with ``isinstance`` against every ability protocol of ``bar.hardware.base``.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator
from pathlib import Path

import pytest

from bar.config import LoadedConfig
from bar.hardware import (
    Hardware,
    MitCanHardware,
    MockHardware,
    MockHardwareSpec,
    MujocoHardware,
)
from bar.hardware.base import HasCounters, HasDiagnostics, HasExitReport, SimulatedHardware
from bar.runtime.stack import make_hardware
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[3]
ABILITIES = {"simulated": SimulatedHardware, "diagnostics": HasDiagnostics,
             "counters": HasCounters, "exit_report": HasExitReport}


@functools.cache
def loaded(config: str) -> LoadedConfig:
    """One validation per robot file for the whole module."""
    report = validate_path(ROOT / "configs" / config)
    assert report.loaded is not None, report.problems
    return report.loaded


def backend(name: str) -> Hardware:
    config = {"mock": "bar_lite.yaml", "mujoco": "bar_lite.yaml",
              "mit_can": "bar_lite_can.yaml"}[name]
    config_file = loaded(config)
    if name == "mock":
        robot = config_file.robot
        return MockHardware(MockHardwareSpec(), robot.joint_names,
                            [j.effort_limit for j in robot.joints])
    return make_hardware(config_file)


@pytest.fixture(params=["mock", "mujoco", "mit_can"])
def hardware(request: pytest.FixtureRequest) -> Iterator[tuple[str, Hardware]]:
    hw = backend(request.param)
    yield request.param, hw
    hw.stop()


EXPECTED = {
    "mock": {"simulated"},
    "mujoco": {"simulated"},
    "mit_can": {"diagnostics", "counters", "exit_report"},
}
CLASSES = {"mock": MockHardware, "mujoco": MujocoHardware, "mit_can": MitCanHardware}


def test_each_backend_has_exactly_its_abilities(hardware: tuple[str, Hardware]) -> None:
    name, hw = hardware
    assert isinstance(hw, CLASSES[name])
    assert isinstance(hw, Hardware)
    has = {ability for ability, proto in ABILITIES.items() if isinstance(hw, proto)}
    assert has == EXPECTED[name]


def test_what_an_ability_promises_is_there(hardware: tuple[str, Hardware]) -> None:
    _, hw = hardware
    if isinstance(hw, HasDiagnostics):
        values = hw.diagnostics()
        assert values and all(isinstance(v, float) for v in values.values())
    if isinstance(hw, HasCounters):
        counts = hw.counters.as_dict()
        assert counts and all(isinstance(v, int) for v in counts.values())
    if isinstance(hw, HasExitReport):
        assert isinstance(hw.exit_report, str)
    if isinstance(hw, SimulatedHardware):
        hw.step(0.002)  # advances without a start: a simulated backend is always ready


class DiagnosticsOnly:
    """A third-party object with only one ability: no probing by name elsewhere needed."""

    def diagnostics(self) -> dict[str, float]:
        return {"temperature": 40.0}


def test_a_plugin_with_one_ability_is_seen_as_having_just_that() -> None:
    plugin = DiagnosticsOnly()
    assert isinstance(plugin, HasDiagnostics)
    assert not any(isinstance(plugin, p) for p in (HasCounters, HasExitReport,
                                                   SimulatedHardware))
