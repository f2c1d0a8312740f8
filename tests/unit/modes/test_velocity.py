"""The velocity command: sticks and /cmd_vel requests → a clamped, gated /velocity_command.

The whole bar_lite stack on mock hardware, ticked in simulated time; requests go on the
stack's bus as any node (the ROS 2 bridge, a script, Zenoh) would put them.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from bar.config.velocity import velocity_ranges
from bar.hardware import MockHardware, MockHardwareSpec
from bar.modes.params import JoyBindings
from bar.modes.velocity import stick_command
from bar.msgs import Header, Joy, Twist
from bar.policy.command import (
    CMD_VEL_TOPIC,
    DEFAULT_RANGES,
    VELOCITY_COMMAND_TOPIC,
    resolve_ranges,
    twist,
)
from bar.runtime import ControlLoop, Stack, build_stack
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[3]
REPORT = validate_path(ROOT / "configs/bar_lite.yaml")
assert REPORT.loaded is not None and REPORT.chart is not None, REPORT.problems
LOADED, CHART = REPORT.loaded, REPORT.chart
RANGES = np.array([[-0.5, 1.0], [-0.4, 0.4], [-1.0, 1.0]])
MODE_TICKS = 12  # one 50 Hz mode-manager period is 10 ticks at 500 Hz


def test_sticks_map_axes_signs_deadzone_and_ranges() -> None:
    bindings = JoyBindings(velocity_axes=[1, 0, 3], velocity_signs=[1, -1, 1],
                           velocity_deadzone=0.2)
    out = np.zeros(3)
    axes = [0.6, 1.0, 0.0, -0.1, 0.0, 1.0, 0.0, 0.0]
    stick_command(axes, bindings, RANGES, out)
    # vx: full stick up → the range's high end; vy: 0.6 flipped, (0.6-0.2)/0.8 of the low
    # end; yaw: inside the deadzone → 0.
    assert out == pytest.approx([1.0, -0.5 * 0.4, 0.0])
    stick_command([0.0, -0.6], bindings, RANGES, out)  # back: the low end; a short Joy: 0
    assert out == pytest.approx([-0.5 * 0.5, 0.0, 0.0])


def test_an_unused_component_reads_zero() -> None:
    bindings = JoyBindings(velocity_axes=[1, -1, 3])
    out = np.ones(3)
    stick_command([1.0, 1.0, 0.0, 1.0], bindings, RANGES, out)
    assert out == pytest.approx([1.0, 0.0, 1.0])


def test_ranges_come_from_the_joy_params_then_the_policy_then_slow_defaults() -> None:
    ranges = resolve_ranges({"lin_vel_x": [-0.2, 0.3]},
                            {"lin_vel_x": [-1, 1], "lin_vel_y": [-0.7, 0.7]})
    assert ranges.tolist() == [[-0.2, 0.3], [-0.7, 0.7], list(DEFAULT_RANGES["ang_vel_z"])]


def test_a_robot_file_without_policy_ranges_gets_the_slow_defaults() -> None:
    # bar_lite's demo policy has no command_ranges.
    assert velocity_ranges(LOADED).tolist() == [list(DEFAULT_RANGES[k]) for k in
                                               ("lin_vel_x", "lin_vel_y", "ang_vel_z")]


def test_joy_ranges_out_of_order_are_refused() -> None:
    with pytest.raises(ValueError, match=r"lin_vel_x \[1.0, -1.0\] must have low <= high"):
        JoyBindings(velocity_ranges={"lin_vel_x": [1.0, -1.0]})


class Live:
    """A stack ticked in simulated time, with the last /velocity_command it published."""

    def __init__(self, stack: Stack, loop: ControlLoop) -> None:
        self.stack, self.loop = stack, loop
        self.published: list[Twist] = []
        stack.bus.subscribe(VELOCITY_COMMAND_TOPIC, self.published.append)
        self.cmd_vel = stack.bus.publisher(CMD_VEL_TOPIC)
        self.joy = stack.bus.publisher("/joy")

    def ticks(self, n: int = MODE_TICKS) -> None:
        for _ in range(n):
            self.loop.tick()

    @property
    def command(self) -> list[float]:
        last = self.published[-1]
        return [float(last.linear[0]), float(last.linear[1]), float(last.angular[2])]

    def intent(self, name: str) -> None:
        assert self.stack.bus.call(f"/bar/mode/{name}").success
        self.ticks()

    def walk_ready(self) -> None:
        """damp, load, standby to its end (4 s), start_locomotion."""
        self.intent("damp")
        self.intent("load")
        self.ticks(int(4.5 * 500))
        self.intent("start_locomotion")
        assert self.stack.mode_manager.state == "locomotion"


@pytest.fixture
def live() -> Iterator[Live]:
    robot = LOADED.robot
    hw = MockHardware(MockHardwareSpec(), robot.joint_names,
                      [j.effort_limit for j in robot.joints])
    stack = build_stack(LOADED, hardware=hw, chart=CHART)
    stack.mode_manager.velocity.ranges[:] = RANGES
    loop = ControlLoop(stack)
    loop.start()
    try:
        yield Live(stack, loop)
    finally:
        loop.stop()


def test_a_request_is_clamped_and_published(live: Live) -> None:
    live.ticks()
    assert live.command == [0.0, 0.0, 0.0]  # published from the start, at the mode rate
    live.cmd_vel.publish(twist(2.0, -0.1, -3.0))
    live.ticks()
    assert live.command == pytest.approx([1.0, -0.1, -1.0])


def test_the_policy_controller_reads_the_command(live: Live) -> None:
    live.walk_ready()
    live.cmd_vel.publish(twist(0.5, 0.25, 0.0))
    live.ticks(30)
    controller = live.stack.manager.controller("rl_policy_controller")
    frame = controller.engine.frame  # type: ignore[attr-defined]
    assert frame.velocity_command.tolist() == pytest.approx([0.5, 0.25, 0.0])


def test_every_transition_zeroes_the_command(live: Live) -> None:
    live.walk_ready()
    assert live.command == [0.0, 0.0, 0.0]
    live.cmd_vel.publish(twist(0.5, 0.0, 0.2))
    live.ticks()
    assert live.command == pytest.approx([0.5, 0.0, 0.2])
    live.intent("damp")
    assert live.command == [0.0, 0.0, 0.0]
    live.intent("load")  # nothing new was asked: the old request does not come back
    live.ticks(int(4.5 * 500))
    live.intent("start_locomotion")
    assert live.command == [0.0, 0.0, 0.0]


def test_a_fault_zeroes_the_command_and_drops_requests_while_it_lasts(live: Live) -> None:
    live.walk_ready()
    live.cmd_vel.publish(twist(0.5, 0.0, 0.0))
    live.ticks()
    assert live.command[0] == pytest.approx(0.5)
    live.stack.safety.inject("tilt")
    live.ticks()
    assert live.command == [0.0, 0.0, 0.0]
    assert live.stack.mode_manager.state == "damping"
    live.cmd_vel.publish(twist(0.3, 0.0, 0.0))
    live.ticks()
    assert live.command == [0.0, 0.0, 0.0]
    live.stack.safety.clear_injected()
    live.ticks()
    assert live.command == [0.0, 0.0, 0.0]  # the request made during the fault is gone


def test_a_non_finite_request_is_dropped_and_counted(live: Live) -> None:
    live.cmd_vel.publish(twist(0.3, 0.0, 0.0))
    live.ticks()
    live.cmd_vel.publish(twist(float("nan"), 0.0, 0.0))
    live.cmd_vel.publish(Twist(Header(0.0), np.zeros(1), np.zeros(1)))  # too short
    live.ticks()
    assert live.command == pytest.approx([0.3, 0.0, 0.0])
    assert live.stack.mode_manager.velocity.rejected == 1  # the newest one only is read


def _pad(axes: list[float]) -> Joy:
    return Joy(Header(0.0), axes, [0] * 11)


def test_the_sticks_command_and_a_lost_pad_zeroes_it(live: Live) -> None:
    live.joy.publish(_pad([0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    live.ticks()
    assert live.command == pytest.approx([(0.5 - 0.1) / 0.9 * 1.0, 0.0, 0.0])
    # A pad at rest does not override a request from elsewhere: only changes count.
    live.cmd_vel.publish(twist(0.2, 0.0, 0.0))
    live.joy.publish(_pad([0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    live.ticks()
    assert live.command == pytest.approx([0.2, 0.0, 0.0])
    live.ticks(int(0.7 * 500))  # joy.lost_timeout_s is 0.5 s
    assert live.stack.mode_manager.joy_lost
    assert live.command == [0.0, 0.0, 0.0]
