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
from bar.hardware.base import (
    ExposesMujoco,
    HasBusCounters,
    HasCounters,
    HasDiagnostics,
    HasExitReport,
    HasFirmwareSimulation,
    HasMotorFaults,
    SimulatedHardware,
    WatchesFloatingBase,
)
from bar.runtime.stack import make_hardware
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[3]
ABILITIES = {"simulated": SimulatedHardware, "diagnostics": HasDiagnostics,
             "counters": HasCounters, "exit_report": HasExitReport,
             "bus_counters": HasBusCounters, "motor_faults": HasMotorFaults,
             "firmware_simulation": HasFirmwareSimulation, "base_watch": WatchesFloatingBase,
             "mujoco": ExposesMujoco}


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
    "mujoco": {"simulated", "base_watch", "mujoco"},
    "mit_can": {"diagnostics", "counters", "exit_report", "bus_counters", "motor_faults",
                "firmware_simulation"},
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
    if isinstance(hw, HasBusCounters):
        buses = hw.bus_counters()
        assert buses and all(isinstance(c, dict) for c in buses.values())
    if isinstance(hw, HasMotorFaults):
        assert list(hw.faults.history) == []  # nothing has run, nothing has faulted
    if isinstance(hw, HasFirmwareSimulation):
        assert hw.sim is not None  # bar_lite_can.yaml's buses are simulated
        assert isinstance(hw.sim.pids, dict)
    if isinstance(hw, WatchesFloatingBase):
        assert hw.diverged == ""
        # bar_lite stands on a fixed base: nothing to release, nothing to fall
        assert hw.base is None and hw.base_summary() is None
        assert "fixed" in hw.release_support(0.0, "test")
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


def test_a_mock_initial_pose_of_the_wrong_length_is_a_located_problem() -> None:
    robot = loaded("bar_lite.yaml").robot
    spec = MockHardwareSpec(initial_position=[0.0, 0.1])
    problems = spec.problems(robot.joint_limits(), ROOT, 500.0)
    assert problems == [("initial_position", f"2 values for {len(robot.joints)} joints")]
    assert MockHardwareSpec().problems(robot.joint_limits(), ROOT, 500.0) == []
