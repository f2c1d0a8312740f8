"""A fallen floating base is a safety fault: a real MuJoCo pole toppling, watched by BaseWatch."""

from __future__ import annotations

import mujoco
import pytest

from bar.control import JointLimits
from bar.hardware.base import HardwareState
from bar.hardware.mujoco_base import BaseWatch
from bar.hardware.mujoco_spec import FELL_FRACTION
from bar.msgs import FaultKind
from bar.safety import SafetyMonitor, SafetySpec
from bar.transport import Bus

# A 1 m pole standing on its end on a floor, leaning a little: it topples.
POLE = """
<mujoco>
  <option timestep="0.002"/>
  <worldbody>
    <geom type="plane" size="5 5 0.1"/>
    <body name="pole" pos="0 0 1.0" euler="0 0.1 0">
      <freejoint/>
      <geom type="capsule" fromto="0 0 0 0 0 -0.95" size="0.04" mass="2"/>
      <body name="tip" pos="0 0 0">
        <joint name="j" type="hinge" axis="0 1 0" range="-1 1"/>
        <geom type="sphere" size="0.05" mass="0.1"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def _pole() -> tuple[mujoco.MjModel, mujoco.MjData, BaseWatch]:
    model = mujoco.MjModel.from_xml_string(POLE)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    watch = BaseWatch(model, data, model.body("pole").id, None, FELL_FRACTION)
    watch.start()
    return model, data, watch


def _monitor(max_tilt: float | None) -> SafetyMonitor:
    limits = [JointLimits("j", -1.0, 1.0, 100.0, 100.0, 500.0, 50.0)]
    return SafetyMonitor(SafetySpec(max_tilt=max_tilt), limits, Bus())


def _run_until_fallen(model: mujoco.MjModel, data: mujoco.MjData, watch: BaseWatch,
                      monitor: SafetyMonitor, seconds: float = 5.0) -> list[FaultKind]:
    state = HardwareState.zeros(1)
    state.has_imu = False
    t = 0.0
    while t < seconds:
        mujoco.mj_step(model, data, nstep=5)
        t += 0.01
        watch.update(t)
        state.last_update.fill(t)
        status = monitor.check(t, state)
        if not status.ok:
            return [f.kind for f in status.faults]
    return []


def test_a_base_tilting_past_max_tilt_has_fallen_and_faults() -> None:
    model, data, watch = _pole()
    monitor = _monitor(max_tilt=0.8)
    monitor.watch_base(watch)
    assert watch.max_tilt == 0.8, "the monitor's limit judges the tilt"
    assert monitor.check(0.0, _fresh()).ok, "standing: no fault"
    kinds = _run_until_fallen(model, data, watch, monitor)
    assert kinds == [FaultKind.FALL]
    assert "tilted" in watch.fall and watch.fall_value > 0.8 and watch.fall_limit == 0.8
    assert watch.fell and watch.unexpected_fall.startswith("the robot fell")


def test_without_a_tilt_limit_a_base_below_its_fall_height_has_fallen() -> None:
    model, data, watch = _pole()
    monitor = _monitor(max_tilt=None)
    monitor.watch_base(watch)
    kinds = _run_until_fallen(model, data, watch, monitor)
    assert kinds == [FaultKind.FALL]
    assert "high, below" in watch.fall
    assert watch.fall_value < watch.fall_limit == pytest.approx(watch.fall_height)
    # Half its standing height above the lowest point it had at start.
    assert watch.fall_height == pytest.approx(1.0 - 0.5 * watch.standing_height, abs=0.06)


def test_the_fault_stays_once_fallen_and_an_expected_fall_does_not_end_the_run() -> None:
    model, data, watch = _pole()
    monitor = _monitor(max_tilt=0.8)
    monitor.watch_base(watch)
    watch.expect_fall(0.0)
    assert _run_until_fallen(model, data, watch, monitor) == [FaultKind.FALL]
    assert watch.fell and watch.unexpected_fall == ""
    assert not monitor.check(100.0, _fresh(100.0)).ok, "a robot on the floor stays a fault"


def test_a_fall_before_it_was_expected_still_ends_the_run() -> None:
    model, data, watch = _pole()
    monitor = _monitor(max_tilt=0.8)
    monitor.watch_base(watch)
    _run_until_fallen(model, data, watch, monitor)
    watch.expect_fall(10.0)
    assert watch.unexpected_fall


def _fresh(t: float = 0.0) -> HardwareState:
    state = HardwareState.zeros(1)
    state.has_imu = False
    state.last_update.fill(t)
    return state
