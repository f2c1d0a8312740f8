"""The driver's view of each CAN bus: its motors, reply table and counters."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import can
import numpy as np

from bar.hardware.mit.mapping import Motor


@dataclass
class Counters:
    """Events counted while running (reported on /diagnostics and at exit)."""

    frames_sent: int = 0
    frames_received: int = 0
    send_errors: int = 0
    late_replies: int = 0
    """Replies that came after their tick's window (taken at the next read)."""
    missed_replies: int = 0
    """Motor-ticks with no reply inside the window."""
    unknown_id: int = 0
    bad_length: int = 0
    error_frames: int = 0
    special_frame_collisions: int = 0
    """Commands moved one position count so as not to be a special frame."""
    non_finite_commands: int = 0
    fault_events: int = 0

    def as_dict(self) -> dict[str, int]:
        """Name → count."""
        return asdict(self)


@dataclass
class BusCounters:
    """One bus's frame counters (``bar run --summary`` reports them per bus)."""

    sent: int = 0
    received: int = 0
    late: int = 0
    """Replies taken after their tick's window."""
    missed: int = 0
    """Motor-ticks with no reply inside the window."""
    unknown_id: int = 0
    bad_length: int = 0
    send_errors: int = 0

    def as_dict(self) -> dict[str, int]:
        """Name → count."""
        return asdict(self)


class Bus:
    """One opened channel, the motors on it, and its reply lookup table."""

    def __init__(self, name: str, channel: str, motors: list[Motor]) -> None:
        self.name = name
        self.channel = channel
        self.index = np.array([m.index for m in motors], dtype=np.intp)
        self.rows = [m.index for m in motors]
        self.motors = motors
        self.messages = [can.Message(arbitration_id=m.can_id, data=bytes(8), is_extended_id=False)
                         for m in motors]
        self.route: dict[tuple[int, int], int] = {
            key: m.index for m in motors for key in m.reply_keys()
        }
        # Arbitration id → 256 entries by byte 0 → motor index (-1: none): a reply is
        # filed with two lookups, no search and no tuple built.
        self.table: dict[int, list[int]] = {}
        for (arb, byte0), i in self.route.items():
            self.table.setdefault(arb, [-1] * 256)[byte0] = i
        self.bus: can.BusABC | None = None
        self.fd = -1
        """The bus's file descriptor (-1: it has none, e.g. python-can's virtual bus)."""
        self.pending = 0
        self.counts = BusCounters()
        self.warned: set[object] = set()
