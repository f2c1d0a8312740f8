"""Hostile input on a live stack's /joy: the mode manager stays up, the loop keeps its rate.

The whole bar_lite stack on mock hardware with its own Zenoh bridge (``for_stack``) on a
free loopback port, and a second Zenoh session putting raw payloads on the stack's keys.
The loop ticks in simulated time: nothing here measures the wall clock.
"""

from __future__ import annotations

import math
import socket
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import zenoh

from bar.hardware import MockHardware, MockHardwareSpec
from bar.modes.mode_manager import MAX_JOY_BUTTONS, joy_problem
from bar.msgs import Header, JointState, Joy
from bar.runtime import ControlLoop, Stack, build_stack
from bar.runtime.script import parse_script
from bar.runtime.session import run_session
from bar.transport import Bus
from bar.transport.codec import encode
from bar.transport.zenoh_bridge import ZenohBridge, topic_key
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[2]
REPORT = validate_path(ROOT / "configs/bar_lite.yaml")
assert REPORT.loaded is not None and REPORT.chart is not None, REPORT.problems
LOADED, CHART = REPORT.loaded, REPORT.chart
WAIT_S = 30.0
JOY_TICKS = 12  # one 50 Hz mode-manager period is 10 ticks at 500 Hz
DAMP = 2  # the X button


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def wait_for(condition: Callable[[], bool], what: str) -> None:
    deadline = time.monotonic() + WAIT_S
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.01)


@dataclass
class Live:
    stack: Stack
    loop: ControlLoop
    bridge: ZenohBridge
    peer: ZenohBridge

    @property
    def joy_key(self) -> str:
        return topic_key(self.bridge.prefix, "/joy")

    def put(self, payload: bytes) -> None:
        # BLOCK: Zenoh's default for a put drops it when the link is busy; these must arrive.
        self.peer.session.put(self.joy_key, payload,
                              congestion_control=zenoh.CongestionControl.BLOCK)

    def ticks(self, n: int) -> None:
        for _ in range(n):
            self.loop.tick()


def pad(*held: int) -> Joy:
    return Joy(Header(0.0), [0.0] * 8, [1 if i in held else 0 for i in range(11)])


@pytest.fixture
def live() -> Iterator[Live]:
    robot = LOADED.robot
    hw = MockHardware(MockHardwareSpec(), robot.joint_names,
                      [j.effort_limit for j in robot.joints])
    stack = build_stack(LOADED, hardware=hw, chart=CHART)
    loop = ControlLoop(stack)
    loop.start()
    spec = LOADED.config.transport.model_copy(update={"listen": [free_endpoint()]})
    bridge = ZenohBridge.for_stack(stack.bus, spec).open()
    peer = ZenohBridge(Bus(), connect=spec.peer_endpoints(),
                       key_prefix=spec.key_space()).open()
    key = topic_key(spec.key_space(), "/joy")

    def linked() -> bool:  # the stack's /joy subscriber is known to the peer
        peer.session.put(key, encode(pad()))
        time.sleep(0.02)
        return bridge.received["/joy"] > 0

    wait_for(linked, "the link")
    try:
        yield Live(stack, loop, bridge, peer)
    finally:
        peer.close()
        bridge.close()
        loop.stop()


def test_the_stacks_keys_carry_the_robots_name(live: Live) -> None:
    assert live.bridge.prefix == "bar/bar_lite"
    assert live.joy_key == "bar/bar_lite/joy"


def test_a_wrong_type_on_joy_is_dropped_and_the_mode_manager_lives(live: Live) -> None:
    mm = live.stack.mode_manager
    live.put(encode(JointState(Header(0.0), ["a"], np.ones(1), np.ones(1), np.ones(1))))
    wait_for(lambda: live.bridge.rejected["/joy"]["wrong_type"] == 1, "the rejection")
    live.ticks(JOY_TICKS)
    assert live.loop.mode_manager_failure == ""
    before = live.bridge.received["/joy"]
    live.put(encode(pad(DAMP)))
    wait_for(lambda: live.bridge.received["/joy"] > before, "the press")
    live.ticks(JOY_TICKS)
    assert live.loop.mode_manager_failure == ""
    assert mm.state == "damping"


def test_a_joy_of_two_million_buttons_never_reaches_the_loop(live: Live) -> None:
    huge = encode(Joy(Header(0.0), [0.0] * 8, [1] * 2_000_000))  # 8 MB
    before = live.bridge.received["/joy"]
    for _ in range(3):
        live.put(huge)
    wait_for(lambda: live.bridge.rejected["/joy"]["too_large"] == 3, "three rejections")
    live.ticks(JOY_TICKS)
    assert live.bridge.received["/joy"] == before
    assert live.stack.mode_manager.rejected_inputs["/joy"] == 0  # the bridge stopped them
    assert live.stack.mode_manager.state == "zero_torque"


def test_rejections_are_in_the_sessions_summary(live: Live) -> None:
    live.put(b"garbage")
    live.put(encode(JointState(Header(0.0), [], np.zeros(0), np.zeros(0), np.zeros(0))))
    wait_for(lambda: sum(live.bridge.rejected["/joy"].values()) == 2, "two rejections")
    summary = run_session(live.loop, parse_script("0.05:damp"), duration=0.1)
    transport = summary.as_dict()["extra"]["transport"]["bar/bar_lite"]
    assert transport["rejected"] == {"/joy": {"malformed": 1, "wrong_type": 1}}
    assert transport["received"]["/joy"] >= 1


BAD_JOYS = {
    "nan axes": Joy(Header(0.0), [math.nan] * 8, [0, 0, 1] + [0] * 8),
    "infinite axis": Joy(Header(0.0), [math.inf], [0] * 11),
    "negative buttons": Joy(Header(0.0), [0.0] * 8, [-1] * 11),
    "huge button values": Joy(Header(0.0), [0.0] * 8, [2**31 - 1] * 11),
    "a million buttons": Joy(Header(0.0), [], [0, 0, 1] * 333_333),
    "buttons not a list": Joy(Header(0.0), [], None),  # type: ignore[arg-type]
    "text buttons": Joy(Header(0.0), [], ["1"] * 11),  # type: ignore[list-item]
    "float buttons": Joy(Header(0.0), [], [1.0] * 11),  # type: ignore[list-item]
    "not a Joy": JointState(Header(0.0), [], np.zeros(0), np.zeros(0), np.zeros(0)),
}


@pytest.mark.parametrize("name", BAD_JOYS)
def test_a_malformed_joy_on_the_bus_is_counted_and_never_acted_on(live: Live, name: str) -> None:
    mm = live.stack.mode_manager
    live.stack.bus.publisher("/joy").publish(BAD_JOYS[name])
    live.ticks(JOY_TICKS)
    assert live.loop.mode_manager_failure == ""
    assert mm.rejected_inputs["/joy"] == 1
    assert mm.state == "zero_torque"  # the X in some of them was not taken as a press
    live.stack.bus.publisher("/joy").publish(pad(DAMP))
    live.ticks(JOY_TICKS)
    assert mm.state == "damping"


def test_a_stream_of_malformed_joys_does_not_keep_a_lost_pad_alive(live: Live) -> None:
    mm = live.stack.mode_manager
    pub = live.stack.bus.publisher("/joy")
    pub.publish(pad())
    live.ticks(JOY_TICKS)
    live.stack.mode_manager.trigger("damp")
    live.ticks(2)
    assert mm.state == "damping" and not mm.joy_lost
    timeout_ticks = int(LOADED.config.mode_manager.joy.lost_timeout_s * 500) + 2 * JOY_TICKS
    for k in range(timeout_ticks):
        if k % 10 == 0:
            pub.publish(BAD_JOYS["nan axes"])
        live.loop.tick()
    assert mm.joy_lost


def test_joy_problem_names_what_is_wrong() -> None:
    assert joy_problem(pad()) == ""
    assert joy_problem(Joy(Header(0.0), [0.5, -1.0], [True, False])) == ""
    assert joy_problem(Joy(Header(0.0), [], [0] * (MAX_JOY_BUTTONS + 1))).startswith("65 buttons")
    assert joy_problem(Joy(Header(0.0), [math.nan], [])) == "axis value nan is not a finite number"
    assert joy_problem(Joy(Header(0.0), [], [-1])) == "button value -1 is not 0 or 1"
