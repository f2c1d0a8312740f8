"""Opening python-can buses with plain errors, and scanning a bus for motors."""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import can

from bar.errors import HardwareError
from bar.hardware.mit.codec import Special, special_frame

_HINTS = {
    "socketcan": "is the interface up? (ip link set {ch} up type can bitrate {br})",
    "pcan": "is the PEAK driver (PCANBasic) installed and the adapter plugged in?",
    "slcan": "is the serial port right, and pyserial installed?",
    "gs_usb": "is the adapter plugged in, and pyusb installed?",
}


def open_bus(interface: str, channel: str, bitrate: int, options: dict[str, Any]) -> can.BusABC:
    """A python-can bus, or :class:`HardwareError` saying which and why (bitrate included)."""
    try:
        return can.Bus(interface=interface, channel=channel, bitrate=bitrate, **options)
    except Exception as exc:  # python-can raises OSError, CanError, ValueError, ImportError...
        hint = _HINTS.get(interface, "").format(ch=channel, br=bitrate)
        raise HardwareError(
            f"cannot open CAN bus {channel} (interface {interface}, {bitrate:,} bit/s): "
            f"{type(exc).__name__}: {exc}" + (f"; {hint}" if hint else "")
        ) from exc


def drain(bus: can.BusABC, limit: int = 10_000) -> int:
    """Throw away what is queued; return how many frames."""
    n = 0
    while n < limit and bus.recv(timeout=0.0) is not None:
        n += 1
    return n


@dataclass(frozen=True, slots=True)
class ScanHit:
    """One answer to a scan: the id asked, the CAN id the answer came on, its bytes."""

    can_id: int
    reply_id: int
    data: bytes


def scan(bus: can.BusABC, ids: Iterable[int], timeout_s: float = 0.02) -> list[ScanHit]:
    """Ask each id with an exit-motor-mode frame and list who answers.

    Exit-motor-mode is the one frame every MIT-mode firmware answers without moving: a
    motor that was in motor mode goes limp, so scan a robot that is on its stand.
    Answers are attributed to the id just asked (its byte 0 is shown too).
    """
    hits: list[ScanHit] = []
    frame = special_frame(Special.EXIT_MOTOR_MODE)
    drain(bus)
    for can_id in ids:
        bus.send(can.Message(arbitration_id=can_id, data=frame, is_extended_id=False))
        deadline = time.perf_counter() + timeout_s
        while True:
            remaining = deadline - time.perf_counter()
            if remaining <= 0:
                break
            msg = bus.recv(timeout=remaining)
            if msg is None:
                break
            if msg.is_error_frame or msg.arbitration_id == can_id:
                continue
            hits.append(ScanHit(can_id, msg.arbitration_id, bytes(msg.data)))
            break
    return hits
