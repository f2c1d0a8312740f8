"""The loop's /imu/data: built only while someone reads it, current when a reader starts."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from bar.controllers.rl_policy import RLPolicyController
from bar.runtime import ControlLoop, build_stack
from bar.topics import IMU
from bar.validation import validate_path

CONFIG = Path(__file__).resolve().parents[3] / "configs/bar_lite.yaml"


@pytest.fixture
def loop() -> ControlLoop:
    report = validate_path(CONFIG)
    assert report.loaded is not None and report.chart is not None, report.problems
    built = ControlLoop(build_stack(report.loaded, chart=report.chart))
    built.start()
    return built


def policy_of(loop: ControlLoop) -> RLPolicyController:
    policy = loop.stack.manager.controller("rl_policy_controller")
    assert isinstance(policy, RLPolicyController)
    return policy


def test_an_inactive_policy_costs_no_imu_message_and_gets_the_current_one_when_activated(
    loop: ControlLoop,
) -> None:
    mm = loop.stack.mode_manager
    policy = policy_of(loop)
    assert mm.trigger("damp").success and mm.trigger("load").success
    loop.run_for(4.5)  # standby reaches its pose; start_locomotion needs it there
    assert policy.imu.writes == 0, "no message was built for the inactive policy"

    assert mm.trigger("start_locomotion").success, mm.state
    assert "rl_policy_controller" in loop.stack.manager.active_controllers()
    assert policy.imu.writes == 1, "the activated policy was handed the current IMU"
    first = policy.imu.read()
    assert first is not None
    # The IMU as last read: the trigger came between ticks, after the last tick's read.
    assert first.header.stamp == pytest.approx(loop.stack.clock.now() - loop.period)
    assert np.array_equal(first.orientation, loop.stack.hardware.state.imu_orientation)

    for k in range(1, 6):
        loop.tick()
        assert policy.imu.writes == 1 + k, "one message per tick while it runs"
        latest = policy.imu.read()
        assert latest is not None
        assert np.array_equal(latest.angular_velocity,
                              loop.stack.hardware.state.imu_angular_velocity)

    assert mm.trigger("damp").success
    writes = policy.imu.writes
    loop.run_for(0.1)
    assert policy.imu.writes == writes, "deactivated: no message per tick again"


def test_a_tap_sees_imu_data_every_tick_whoever_is_active(loop: ControlLoop) -> None:
    seen: list[Any] = []
    loop.stack.bus.tap(lambda topic, msg: seen.append(msg) if topic == IMU.name else None)
    for _ in range(20):
        loop.tick()
    assert len(seen) == 20
    stamps = [m.header.stamp for m in seen]
    assert stamps == sorted(stamps) and len(set(stamps)) == 20
