"""Gamepad → Joy: the Xbox mapping, a steady rate, a lost pad, and DAMP when it is lost."""

from __future__ import annotations

import os
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

import pytest

from bar.hardware import MockHardware, MockHardwareSpec
from bar.input.gamepad import (
    ABS_HAT0X,
    ABS_RZ,
    ABS_X,
    ABS_Y,
    BTN_SOUTH,
    BTN_TL,
    BTN_X,
    EV_ABS,
    EV_KEY,
    EV_SYN,
    AxisInfo,
    GamepadPublisher,
    GamepadUnavailable,
    JoyState,
    open_evdev,
)
from bar.msgs import Joy
from bar.runtime import ControlLoop, WallClock, build_stack
from bar.transport import Bus
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[3]
XPAD_AXES = {ABS_X: AxisInfo(-32768, 32767, 128), ABS_Y: AxisInfo(-32768, 32767, 128),
             ABS_RZ: AxisInfo(0, 255), ABS_HAT0X: AxisInfo(-1, 1)}


def test_xbox_indices_and_ros_joy_axis_signs() -> None:
    s = JoyState(XPAD_AXES)
    assert len(s.buttons) == 11 and len(s.axes) == 8
    assert s.axes[5] == 1.0  # a released trigger reads 1
    assert s.apply(EV_KEY, BTN_X, 1) and s.buttons[2] == 1
    assert s.apply(EV_KEY, BTN_TL, 1) and s.buttons[4] == 1
    assert not s.apply(EV_KEY, 0x2C0, 1)  # unmapped code
    s.apply(EV_ABS, ABS_X, -32768)
    assert s.axes[0] == 1.0  # stick left is +1
    s.apply(EV_ABS, ABS_Y, 100)
    assert s.axes[1] == 0.0  # inside the flat zone
    s.apply(EV_ABS, ABS_RZ, 255)
    assert s.axes[5] == -1.0  # pressed trigger reads -1
    s.apply(EV_ABS, ABS_HAT0X, 1)
    assert s.axes[6] == -1.0  # d-pad right is -1
    s.apply(EV_KEY, BTN_X, 0)
    joy = s.joy(1.0)
    assert joy.buttons[2] == 0 and joy.buttons[4] == 1 and joy.header.stamp == 1.0


class FakePad:
    """Stands in for evdev.InputDevice: a pipe to select on, events fed by the test."""

    def __init__(self, name: str = "Fake Xbox pad") -> None:
        self.name, self.path, self.axes = name, "/dev/input/event99", dict(XPAD_AXES)
        self._r, self._w = os.pipe()
        self._events: deque[tuple[int, int, int]] = deque()
        self.unplugged = False
        self.closed = False

    def press(self, *codes: int, value: int = 1) -> None:
        for code in codes:
            self._events.append((EV_KEY, code, value))
        self._events.append((EV_SYN, 0, 0))
        os.write(self._w, b"x")

    def unplug(self) -> None:
        self.unplugged = True
        os.write(self._w, b"x")

    def fileno(self) -> int:
        return self._r

    def events(self) -> Iterable[tuple[int, int, int]]:
        if self.unplugged:
            raise OSError(19, "No such device")
        os.read(self._r, 4096)
        out = list(self._events)
        self._events.clear()
        return out

    def close(self) -> None:
        self.closed = True


class Socket:
    """Where the fake pad is plugged in (the opener sees it or not)."""

    def __init__(self) -> None:
        self.pad: FakePad | None = FakePad()
        self.opened: list[FakePad] = []

    def open(self, device: str) -> FakePad:
        if self.pad is None or self.pad.unplugged:
            raise GamepadUnavailable(f"no gamepad at {device}")
        self.opened.append(self.pad)
        return self.pad


def wait_for(cond: Callable[[], bool], timeout: float = 30.0) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end and not cond():
        time.sleep(0.005)
    return cond()


@pytest.fixture
def socket() -> Iterator[Socket]:
    yield Socket()


def test_publishes_steadily_stops_when_unplugged_and_reopens(socket: Socket) -> None:
    bus = Bus()
    got: list[Joy] = []
    lock = threading.Lock()

    def keep(m: Joy) -> None:
        with lock:
            got.append(m)

    bus.subscribe("/joy", keep)
    events: list[str] = []
    pub = GamepadPublisher(bus, "fake", rate_hz=100.0, opener=socket.open, reopen_s=0.02,
                           on_event=events.append)
    pub.start()
    try:
        assert wait_for(lambda: len(got) >= 10)  # it publishes with nothing pressed
        assert socket.pad is not None
        socket.pad.press(BTN_SOUTH)
        assert wait_for(lambda: got[-1].buttons[0] == 1)
        socket.pad.unplug()
        assert wait_for(lambda: not pub.connected.is_set())
        with lock:
            n = len(got)
        time.sleep(0.1)
        with lock:
            assert len(got) == n  # silence while the pad is gone
        socket.pad = FakePad("Fake pad again")
        assert wait_for(lambda: pub.connected.is_set() and len(got) > n + 3)
        assert got[-1].buttons[0] == 0  # a fresh pad starts released
    finally:
        pub.stop()
    assert pub.losses == 1
    assert any("lost" in e for e in events) and any("Fake pad again" in e for e in events)
    assert socket.opened[0].closed


def test_opening_a_pad_that_cannot_be_opened_says_why() -> None:
    try:
        import evdev
    except ImportError:
        with pytest.raises(GamepadUnavailable, match=r"pip install 'bar\[gamepad\]'"):
            open_evdev("auto")
        return
    if evdev.list_devices():
        pytest.skip("this machine has input devices; not opening them in a test")
    with pytest.raises(GamepadUnavailable, match="no gamepad found"):
        open_evdev("auto")
    with pytest.raises(GamepadUnavailable, match="cannot open gamepad /dev/input/event99"):
        open_evdev("/dev/input/event99")


def test_a_lost_gamepad_drops_a_stiff_robot_to_damping(socket: Socket) -> None:
    report = validate_path(ROOT / "configs" / "bar_lite_can.yaml")
    assert report.loaded is not None
    robot = report.loaded.robot
    hw = MockHardware(MockHardwareSpec(), robot.joint_names, [j.effort_limit for j in robot.joints])
    stack = build_stack(report.loaded, hardware=hw, clock=WallClock(), chart=report.chart)
    loop = ControlLoop(stack)
    mm = stack.mode_manager
    pub = GamepadPublisher(stack.bus, "fake", opener=socket.open, reopen_s=0.05)
    loop.start()
    pub.start()
    pad = socket.pad
    assert pad is not None

    def tick_until(cond: Callable[[], bool], timeout: float = 30.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end and not cond():
            loop.tick()
            time.sleep(0.002)
        return cond()

    try:
        assert tick_until(lambda: pub.published > 5)
        pad.press(BTN_X)  # X: DAMP
        assert tick_until(lambda: mm.state == "damping")
        pad.press(BTN_X, value=0)
        pad.press(BTN_TL, BTN_SOUTH)  # L1+A: LOAD
        assert tick_until(lambda: mm.state == "standby")
        pad.unplug()
        assert tick_until(lambda: mm.state == "damping")
    finally:
        pub.stop()
        loop.stop()
    last = mm.transitions[-1]
    assert (last.source, last.target, last.cause) == ("standby", "damping", "gamepad lost")
    assert mm.joy_lost
