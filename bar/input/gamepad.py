"""Linux gamepads through evdev, published as Joy on ``/joy`` at a steady rate.

Buttons and axes get the indices of the Xbox layout that ``mode_manager.joy.*`` bindings
use (the ROS ``joy`` driver's order for an Xbox 360 pad on Linux's ``xpad`` driver):

=====  ======  ===== ======  =====  =====  ====  =====  =====  ======  ======
index  0       1     2       3      4      5     6      7      8       9 / 10
=====  ======  ===== ======  =====  =====  ====  =====  =====  ======  ======
button A       B     X       Y      LB     RB    BACK   START  GUIDE   L3 / R3
axis   left X  left Y LT     right X right Y RT  d-pad X d-pad Y
=====  ======  ===== ======  =====  =====  ====  =====  =====  ======  ======

Axes are scaled to [−1, 1] from the device's own range and, as ROS ``joy`` does, negated:
left and up are positive, a trigger reads 1 released and −1 pressed. Values inside the
device's ``flat`` zone read 0. Other pads report other codes; ``bar joy`` prints live
indices (and raw codes) so that the bindings can be remapped in the robot file.

The publisher runs in a thread. When the device disappears (unplugged, battery) it stops
publishing — the mode manager notices the silence within ``joy.lost_timeout_s`` and acts
as ``joy.on_lost`` says (DAMP by default) — and tries to open it again every
``reopen_s``. ``evdev`` is optional (``pip install 'bar[gamepad]'``); without it the
publisher says so plainly.
"""

from __future__ import annotations

import contextlib
import logging
import select
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from bar.errors import BarError
from bar.msgs import Header, Joy
from bar.topics import JOY
from bar.transport import Bus

log = logging.getLogger(__name__)


# linux/input-event-codes.h (kernel ABI), so that mapping needs no evdev.
EV_SYN, EV_KEY, EV_ABS = 0x00, 0x01, 0x03
BTN_SOUTH, BTN_EAST, BTN_X, BTN_Y = 0x130, 0x131, 0x133, 0x134
BTN_TL, BTN_TR, BTN_SELECT, BTN_START, BTN_MODE = 0x136, 0x137, 0x13A, 0x13B, 0x13C
BTN_THUMBL, BTN_THUMBR = 0x13D, 0x13E
ABS_X, ABS_Y, ABS_Z, ABS_RX, ABS_RY, ABS_RZ = 0x00, 0x01, 0x02, 0x03, 0x04, 0x05
ABS_HAT0X, ABS_HAT0Y = 0x10, 0x11

XBOX_BUTTONS: dict[int, int] = {
    BTN_SOUTH: 0, BTN_EAST: 1, BTN_X: 2, BTN_Y: 3, BTN_TL: 4, BTN_TR: 5, BTN_SELECT: 6,
    BTN_START: 7, BTN_MODE: 8, BTN_THUMBL: 9, BTN_THUMBR: 10,
}
"""evdev key code → Joy button index."""
XBOX_AXES: dict[int, int] = {
    ABS_X: 0, ABS_Y: 1, ABS_Z: 2, ABS_RX: 3, ABS_RY: 4, ABS_RZ: 5, ABS_HAT0X: 6, ABS_HAT0Y: 7,
}
"""evdev absolute-axis code → Joy axis index."""
CODE_NAMES = {
    BTN_SOUTH: "BTN_SOUTH/A", BTN_EAST: "BTN_EAST/B", BTN_X: "BTN_X/NORTH",
    BTN_Y: "BTN_Y/WEST", BTN_TL: "BTN_TL", BTN_TR: "BTN_TR", BTN_SELECT: "BTN_SELECT",
    BTN_START: "BTN_START", BTN_MODE: "BTN_MODE", BTN_THUMBL: "BTN_THUMBL",
    BTN_THUMBR: "BTN_THUMBR",
}
EVDEV_MISSING = ("the gamepad needs the evdev package, which is not installed: "
                 "pip install 'bar[gamepad]' (or pip install evdev)")


class GamepadUnavailable(BarError):
    """No gamepad support here (evdev missing), or no such device."""


@dataclass(frozen=True, slots=True)
class AxisInfo:
    """An absolute axis's range as the device reports it."""

    minimum: int
    maximum: int
    flat: int = 0


class Device(Protocol):
    """What the publisher needs from an input device (evdev.InputDevice, adapted)."""

    name: str
    path: str
    axes: dict[int, AxisInfo]

    def fileno(self) -> int:
        """A descriptor that selects readable when events are waiting."""

    def events(self) -> Iterable[tuple[int, int, int]]:
        """(type, code, value) of every waiting event; OSError when the device is gone."""

    def close(self) -> None:
        """Release the device."""


class JoyState:
    """The pad's current buttons and axes, updated event by event."""

    def __init__(
        self,
        axes: dict[int, AxisInfo],
        button_map: dict[int, int] | None = None,
        axis_map: dict[int, int] | None = None,
    ) -> None:
        self.button_map = XBOX_BUTTONS if button_map is None else button_map
        self.axis_map = XBOX_AXES if axis_map is None else axis_map
        self.info = axes
        self.buttons = [0] * (max(self.button_map.values(), default=-1) + 1)
        self.axes = [0.0] * (max(self.axis_map.values(), default=-1) + 1)
        for code, index in self.axis_map.items():
            if code in axes:
                self.axes[index] = self.scale(code, self._rest(code))

    def _rest(self, code: int) -> int:
        info = self.info[code]
        if code in (ABS_Z, ABS_RZ):
            return info.minimum  # triggers rest at the bottom of their range
        return (info.minimum + info.maximum) // 2

    def scale(self, code: int, value: int) -> float:
        """A raw axis value → [−1, 1], negated (ROS joy's convention), flat zone → 0."""
        info = self.info.get(code)
        if info is None or info.maximum <= info.minimum:
            return 0.0
        centre = (info.minimum + info.maximum) / 2.0
        if code not in (ABS_Z, ABS_RZ) and abs(value - centre) <= info.flat:
            return 0.0
        x = 2.0 * (value - info.minimum) / (info.maximum - info.minimum) - 1.0
        return -max(-1.0, min(1.0, x))

    def apply(self, type_: int, code: int, value: int) -> bool:
        """Take one event; True if it changed a mapped button or axis."""
        if type_ == EV_KEY:
            index = self.button_map.get(code)
            if index is None:
                return False
            pressed = 1 if value else 0
            changed = self.buttons[index] != pressed
            self.buttons[index] = pressed
            return changed
        if type_ == EV_ABS:
            index = self.axis_map.get(code)
            if index is None:
                return False
            scaled = self.scale(code, value)
            changed = self.axes[index] != scaled
            self.axes[index] = scaled
            return changed
        return False

    def joy(self, stamp: float) -> Joy:
        """The current sample."""
        return Joy(Header(stamp), list(self.axes), list(self.buttons))


def open_evdev(device: str) -> Device:
    """Open ``device`` (a /dev/input/event* path, or ``auto`` for the first gamepad)."""
    try:
        import evdev
    except ImportError:
        raise GamepadUnavailable(EVDEV_MISSING) from None
    path = device
    if device == "auto":
        pads = find_gamepads()
        if not pads:
            raise GamepadUnavailable("no gamepad found among /dev/input/event* (is it "
                                     "plugged in, and may this user read /dev/input?)")
        path = pads[0][0]
    try:
        return _EvdevDevice(evdev.InputDevice(path))
    except (OSError, PermissionError) as exc:
        raise GamepadUnavailable(f"cannot open gamepad {path}: {exc}") from exc


def find_gamepads() -> list[tuple[str, str]]:
    """(path, name) of every device with gamepad buttons and axes."""
    try:
        import evdev
    except ImportError:
        raise GamepadUnavailable(EVDEV_MISSING) from None
    out: list[tuple[str, str]] = []
    for path in evdev.list_devices():
        try:
            dev = evdev.InputDevice(path)
        except OSError:
            continue
        caps = dev.capabilities()
        if BTN_SOUTH in caps.get(EV_KEY, []) and EV_ABS in caps:
            out.append((path, dev.name))
        dev.close()
    return out


class _EvdevDevice:
    """evdev.InputDevice behind :class:`Device`."""

    def __init__(self, dev: Any) -> None:
        self._dev = dev
        self.name = str(dev.name)
        self.path = str(dev.path)
        self.axes: dict[int, AxisInfo] = {}
        for code, info in dev.capabilities(absinfo=True).get(EV_ABS, []):
            self.axes[int(code)] = AxisInfo(int(info.min), int(info.max), int(info.flat))

    def fileno(self) -> int:
        return int(self._dev.fd)

    def events(self) -> Iterable[tuple[int, int, int]]:
        try:
            return [(e.type, e.code, e.value) for e in self._dev.read()]
        except BlockingIOError:
            return []

    def close(self) -> None:
        with contextlib.suppress(OSError):
            self._dev.close()


class GamepadPublisher:
    """Publishes the pad's state on ``/joy`` at ``rate_hz``; reopens a lost pad."""

    def __init__(
        self,
        bus: Bus,
        device: str = "auto",
        rate_hz: float = 50.0,
        opener: Callable[[str], Device] = open_evdev,
        reopen_s: float = 0.5,
        on_event: Callable[[str], None] | None = None,
    ) -> None:
        self.device = device
        self.period = 1.0 / rate_hz
        self.opener = opener
        self.reopen_s = reopen_s
        self.on_event = on_event or (lambda message: log.warning("%s", message))
        self._pub = bus.publisher(JOY.name, JOY.qos)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.connected = threading.Event()
        self.published = 0
        self.losses = 0
        self.name = ""

    def check(self) -> None:
        """Open the device once now, so a missing evdev or device is an error at start."""
        self.opener(self.device).close()

    def start(self) -> None:
        """Start publishing in a thread."""
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="gamepad", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the thread (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None

    def _run(self) -> None:
        dev: Device | None = None
        state: JoyState | None = None
        warned = False
        next_pub = time.monotonic()
        while not self._stop.is_set():
            if dev is None:
                try:
                    dev = self.opener(self.device)
                except GamepadUnavailable as exc:
                    if not warned:
                        self.on_event(f"gamepad: {exc}; retrying every {self.reopen_s:g} s")
                        warned = True
                    self._stop.wait(self.reopen_s)
                    continue
                warned = False
                state = JoyState(dev.axes)
                self.name = dev.name
                self.connected.set()
                self.on_event(f"gamepad: {dev.name} ({dev.path}) connected")
                next_pub = time.monotonic()
            assert state is not None
            timeout = max(0.0, next_pub - time.monotonic())
            try:
                ready, _, _ = select.select([dev.fileno()], [], [], timeout)
                if ready:
                    for type_, code, value in dev.events():
                        state.apply(type_, code, value)
            except (OSError, ValueError) as exc:
                self.losses += 1
                self.connected.clear()
                self.on_event(f"gamepad: {self.name} lost ({exc}); no /joy until it is back")
                dev.close()
                dev = None
                continue
            now = time.monotonic()
            if now >= next_pub:
                self._pub.publish(state.joy(now))
                self.published += 1
                next_pub += self.period
                if next_pub < now:
                    next_pub = now + self.period
        if dev is not None:
            dev.close()


def describe(codes: Sequence[int]) -> str:
    """Names of raw key codes, for ``bar joy``."""
    return ", ".join(CODE_NAMES.get(c, f"code {c}") for c in codes)
