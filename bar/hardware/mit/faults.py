"""Which motors are faulted, and why: silence, a fault state, an over-temperature.

:class:`MotorFaults` keeps each motor's last reported status (Damiao state, CubeMars
error code) and temperature, and after every read sets ``motor_fault`` and
``motor_fault_message`` of the hardware state — the safety monitor turns them into faults
naming the joint. A fault follows the present condition: it clears when the motor is
heard again, reports a healthy state, or cools 5 °C below its limit (firmware latches its
own errors until cleared, so those stay). The fast path (nothing changed) is a handful of
array comparisons.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bar.hardware.base import HardwareState
from bar.hardware.mit.codec import (
    DAMIAO_ENABLED,
    FORMAT_CODES,
    Replies,
    ReplyFormat,
    cubemars_error_name,
    damiao_state_name,
)
from bar.hardware.mit.mapping import Motor, MotorMap

log = logging.getLogger("bar.hardware.mit.driver")

TEMPERATURE_HYSTERESIS_C = 5.0
SILENT, STATUS, HOT = 1, 2, 4


HISTORY_LIMIT = 1000


@dataclass(frozen=True, slots=True)
class FaultEvent:
    """A motor's fault began, changed (``message``) or ended (``message`` empty)."""

    t: float
    joint: str
    motor: str
    """The motor as messages name it: joint, bus, id, model."""
    message: str

    def line(self) -> str:
        """How ``bar run`` prints it."""
        if self.message:
            return f"motor fault: {self.motor}: {self.message}"
        return f"motor {self.motor}: healthy again"


class MotorFaults:
    """Fault flags of every motor, from its replies and its silence."""

    def __init__(self, motors: Sequence[Motor], motor_map: MotorMap,
                 reply_timeout_ms: float) -> None:
        n = len(motors)
        self.motors = list(motors)
        self.max_temperature = motor_map.max_temperature
        self.timeout = reply_timeout_ms / 1000.0
        self.timeout_ms = reply_timeout_ms
        self.status = np.full(n, -1, dtype=np.int64)
        """Last reported Damiao state or CubeMars error code (-1: none reported)."""
        self.temperature = np.full(n, np.nan)
        """Last reported temperature (°C; NaN: the motor's form reports none)."""
        self.reason = np.zeros(n, dtype=np.int64)
        """Bit set per motor: SILENT, STATUS, HOT."""
        self.events = 0
        """How many times a motor went from healthy to faulted."""
        self.history: list[FaultEvent] = []
        """Each change of a motor's fault, once (the first :data:`HISTORY_LIMIT`)."""
        self._is_dm = motor_map.formats == FORMAT_CODES[ReplyFormat.DAMIAO]
        self._is_cm = motor_map.formats == FORMAT_CODES[ReplyFormat.CUBEMARS]

    def take(self, index: NDArray[np.intp], replies: Replies) -> None:
        """Keep the status and temperature of freshly decoded replies."""
        has_status = replies.status >= 0
        if has_status.any():
            self.status[index[has_status]] = replies.status[has_status]
        has_temp = np.isfinite(replies.temperature)
        if has_temp.any():
            self.temperature[index[has_temp]] = replies.temperature[has_temp]

    def evaluate(self, time: float, state: HardwareState, report: bool = True) -> list[str]:
        """Update the state's fault flags; return the messages of motors newly faulted."""
        reason = np.where(time - state.last_update > self.timeout, SILENT, 0)
        status_bad = (self._is_dm & (self.status >= 0) & (self.status != DAMIAO_ENABLED)) | (
            self._is_cm & (self.status > 0))
        reason |= np.where(status_bad, STATUS, 0)
        was_hot = (self.reason & HOT) != 0
        limit = self.max_temperature - np.where(was_hot, TEMPERATURE_HYSTERESIS_C, 0.0)
        with np.errstate(invalid="ignore"):
            hot = self.temperature >= limit
        reason |= np.where(hot, HOT, 0)
        if np.array_equal(reason, self.reason):
            return []
        changed = np.flatnonzero(reason != self.reason)
        self.reason = reason
        new: list[str] = []
        for i in changed:
            m = self.motors[i]
            message = self.message(int(i), int(reason[i]), time, state)
            state.motor_fault[i] = bool(reason[i])
            state.motor_fault_message[i] = message
            if message:
                new.append(f"{m.label}: {message}")
                if report:
                    self.events += 1
                    log.warning("motor fault: %s: %s", m.label, message)
            elif report:
                log.warning("motor %s healthy again", m.label)
            if report and len(self.history) < HISTORY_LIMIT:
                self.history.append(FaultEvent(time, m.joint, m.label, message))
        return new

    def message(self, i: int, reason: int, time: float, state: HardwareState) -> str:
        """Motor ``i``'s fault in words (empty when healthy)."""
        parts: list[str] = []
        if reason & SILENT:
            age = (time - state.last_update[i]) * 1000.0
            parts.append(f"no reply for {age:.0f} ms (reply_timeout_ms {self.timeout_ms:g})")
        if reason & STATUS:
            code = int(self.status[i])
            if self._is_dm[i]:
                parts.append(f"reports {damiao_state_name(code)} (Damiao state 0x{code:X})")
            else:
                parts.append(f"reports {cubemars_error_name(code)} (CubeMars error {code})")
        if reason & HOT:
            parts.append(f"temperature {self.temperature[i]:.0f} °C, limit "
                         f"{self.max_temperature[i]:g} °C")
        return "; ".join(parts)
