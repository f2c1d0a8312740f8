"""/diagnostics carries a hardware status exactly when the backend has HasDiagnostics."""

from __future__ import annotations

from pathlib import Path

from bar.hardware import MockHardware, MockHardwareSpec
from bar.runtime import ControlLoop, build_stack
from bar.runtime.wall import WallClockRun
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[3]
REPORT = validate_path(ROOT / "configs/bar_lite.yaml")
assert REPORT.loaded is not None and REPORT.chart is not None, REPORT.problems


class MockWithDiagnostics(MockHardware):
    """The mock backend plus one ability: values for /diagnostics."""

    reads = 0

    def diagnostics(self) -> dict[str, float]:
        return {"temperature_c": 41.5, "reads": float(self.reads)}

    def read(self, time: float) -> None:
        self.reads += 1
        super().read(time)


def statuses(hardware_cls: type[MockHardware]) -> dict[str, dict[str, float]]:
    assert REPORT.loaded is not None
    robot = REPORT.loaded.robot
    hw = hardware_cls(MockHardwareSpec(), robot.joint_names,
                      [j.effort_limit for j in robot.joints])
    loop = ControlLoop(build_stack(REPORT.loaded, hardware=hw, chart=REPORT.chart))
    loop.start()
    try:
        loop.tick()
        array = WallClockRun(loop).diagnostics(loop.stack.clock.now())
    finally:
        loop.stop()
    return {s.name: s.values for s in array.status}


def test_a_backend_with_diagnostics_gets_a_hardware_status_with_its_values() -> None:
    got = statuses(MockWithDiagnostics)
    assert set(got) == {"loop", "hardware"}
    assert got["hardware"] == {"temperature_c": 41.5, "reads": 2.0}  # start + one tick


def test_a_backend_without_diagnostics_gets_none() -> None:
    assert set(statuses(MockHardware)) == {"loop"}
