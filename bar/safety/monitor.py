"""The safety monitor: checks measured state every control tick.

It looks at joint positions (limits plus a margin), velocities, efforts, base tilt from the
IMU (the angle between the base's z axis and the world's, from projected gravity), stale
state, non-finite values (measured, or commanded by a controller in the last cycle), motor
fault flags, and faults injected on purpose (tests, ``bar sim --script 3.0:fault:tilt``).

The fast path — nothing wrong, nothing changed — is a handful of in-place numpy
comparisons and returns the same OK status object, allocating nothing. A status is
published on ``/safety_status`` when it changes and at ``publish_rate_hz`` otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np

from bar.control import JointLimits
from bar.fast_numpy import copyto, count_nonzero
from bar.hardware.base import HardwareState
from bar.msgs import Fault, FaultKind, Header, SafetyStatus
from bar.safety.spec import SafetySpec
from bar.topics import SAFETY_STATUS
from bar.transport import Bus

_min_reduce = np.minimum.reduce


def tilt_from_quaternion(w: float, x: float, y: float, z: float) -> float:
    """Angle (rad) between the body z axis and the world z axis."""
    # R[2,2] of the rotation = cos(tilt) = the z component of projected gravity, negated.
    cos_tilt = 1.0 - 2.0 * (x * x + y * y)
    return math.acos(max(-1.0, min(1.0, cos_tilt)))


class WatchedBase(Protocol):
    """A floating base the hardware follows (:class:`bar.hardware.mujoco_base.BaseWatch`)."""

    max_tilt: float | None
    fall: str
    free_fall: str
    height_min: float
    fall_value: float
    fall_limit: float


def _keys(faults: list[Fault]) -> list[tuple[FaultKind, str]]:
    return [(f.kind, f.joint) for f in faults]


class SafetyMonitor:
    """Turns hardware state into a :class:`SafetyStatus` each tick."""

    def __init__(self, spec: SafetySpec, limits: Sequence[JointLimits], bus: Bus) -> None:
        self.spec = spec
        self.names = [lim.name for lim in limits]
        n = len(limits)
        self._lower = np.array([lim.position_min - spec.position_margin for lim in limits])
        self._upper = np.array([lim.position_max + spec.position_margin for lim in limits])
        self._vmax = np.array([lim.velocity_max * spec.velocity_factor for lim in limits])
        self._tmax = np.array([lim.effort_max * spec.effort_factor for lim in limits])
        self._bad = np.zeros(n, dtype=bool)
        # The fast screen clamps the (3, n) rows q, dq, tau into one box and counts what the
        # clamp changed: a value outside its bounds is moved, a NaN stays NaN (NaN − NaN ≠ 0),
        # ±inf is moved, so the count is 0 exactly when every value is finite and inside (the
        # fault tests below are strict: q > upper, |dq| > vmax). The rows are the backend's
        # ``stacked`` buffer itself when it has one (no copy), else a copy of the three arrays.
        self._joint_rows = np.zeros((3, n))
        self._stacked_for: tuple[object, ...] = ()
        self._rows: np.ndarray = self._joint_rows
        self._clamped = np.zeros((3, n))
        self._screen_lower = np.vstack([self._lower, -self._vmax, -self._tmax])
        self._screen_upper = np.vstack([self._upper, self._vmax, self._tmax])
        self._max_xy2 = (
            None if spec.max_tilt is None else (1.0 - math.cos(min(spec.max_tilt, math.pi))) / 2
        )
        self._scratch = np.zeros(n)
        self._timeout = spec.state_timeout_ms / 1000.0
        self._publish_every = 1.0 / spec.publish_rate_hz
        self._next_publish = 0.0
        self._pub = bus.publisher(SAFETY_STATUS.name, SAFETY_STATUS.qos)
        self._ok = SafetyStatus(ok=True, message="ok")
        self.status = self._ok
        self.injected: dict[str, Fault] = {}
        self.fault_count = 0
        """How many times the status went from OK to a fault."""
        self._base: WatchedBase | None = None

    def watch_base(self, base: WatchedBase) -> None:
        """Fault while ``base`` has fallen (height or tilt) or falls freely; it judges tilt
        by this monitor's ``max_tilt``, from its starting orientation."""
        base.max_tilt = self.spec.max_tilt
        self._base = base

    def inject(self, kind: str, joint: str = "") -> None:
        """Raise a fault on purpose until :meth:`clear_injected` (``kind``: any FaultKind value
        or a free word such as ``tilt``)."""
        try:
            fault_kind = FaultKind(kind)
        except ValueError:
            fault_kind = FaultKind.INJECTED
        self.injected[kind] = Fault(fault_kind, joint, float("nan"), float("nan"))

    def clear_injected(self, kind: str | None = None) -> None:
        """Remove one injected fault, or all of them."""
        if kind is None:
            self.injected.clear()
        else:
            self.injected.pop(kind, None)

    def check(
        self, time: float, state: HardwareState, commands_finite: bool = True
    ) -> SafetyStatus:
        """The status for this tick (published when it changes)."""
        faults = self._faults(time, state, commands_finite)
        if faults:
            message = "; ".join(str(f) for f in faults[:4])
            if len(faults) > 4:
                message += f"; and {len(faults) - 4} more"
            status = SafetyStatus(Header(time), False, faults, message)
            changed = self.status.ok or _keys(self.status.faults) != _keys(faults)
            if self.status.ok:
                self.fault_count += 1
        else:
            status = self._ok
            changed = not self.status.ok
        self.status = status
        if changed or time >= self._next_publish:
            self._next_publish = time + self._publish_every
            if status.ok:
                status.header.stamp = time
            self._pub.publish(status)
        return status

    def _flag(
        self, faults: list[Fault], kind: FaultKind, values: np.ndarray, limits: np.ndarray
    ) -> None:
        for i in np.flatnonzero(self._bad):
            faults.append(Fault(kind, self.names[i], float(values[i]), float(limits[i])))

    def _screen(self, time: float, s: HardwareState) -> bool:
        """True when every joint is finite and inside every bound (no allocation)."""
        p, dq, tau, stacked = s.position, s.velocity, s.effort, s.stacked
        bound = self._stacked_for
        if not bound or p is not bound[0] or dq is not bound[1] or tau is not bound[2] \
                or stacked is not bound[3]:
            self._bind(p, dq, tau, stacked)
        rows = self._rows
        if rows is self._joint_rows:
            copyto(rows[0], p)
            copyto(rows[1], dq)
            copyto(rows[2], tau)
        c = self._clamped
        np.maximum(rows, self._screen_lower, out=c)
        np.minimum(c, self._screen_upper, out=c)
        np.subtract(c, rows, out=c)
        if count_nonzero(c):
            return False
        ages = s.last_update
        if len(ages) != len(p) or not len(ages):
            return True  # no per-joint time (a simulation reads every joint every tick)
        # Stale when time − last_update > timeout for some joint; the subtraction is monotone,
        # so the oldest joint decides. A NaN time propagates and is sent to _classify.
        return time - float(_min_reduce(ages)) <= self._timeout

    def _bind(self, p: np.ndarray, dq: np.ndarray, tau: np.ndarray,
              stacked: np.ndarray | None) -> None:
        """Screen ``stacked`` itself when its rows are exactly q, dq, tau (checked when the
        arrays change), else copies of the three."""
        self._stacked_for = (p, dq, tau, stacked)
        ok = stacked is not None and stacked.shape == (3, len(p)) and all(
            a.shape == row.shape and a.strides == row.strides
            and a.__array_interface__["data"][0] == row.__array_interface__["data"][0]
            for a, row in zip((p, dq, tau), stacked, strict=True)
        )
        self._rows = stacked if ok and stacked is not None else self._joint_rows

    def _faults(self, time: float, s: HardwareState, commands_finite: bool) -> list[Fault]:
        if (
            self._screen(time, s)
            and commands_finite
            and not self.injected
            and not (self.spec.motor_faults and count_nonzero(s.motor_fault))
            and not self._tilted(s)
            and not (self._base is not None and (self._base.fall or self._base.free_fall))
        ):
            return []
        return self._classify(time, s, commands_finite)

    def _tilted(self, s: HardwareState) -> bool:
        if self._max_xy2 is None or not s.has_imu:
            return False
        w, x, y, z = s.imu_orientation.tolist()
        # cos(tilt) = 1 − 2(x² + y²): compare x² + y² with its bound; NaN counts as tilted.
        xy2 = x * x + y * y + 0.0 * (w + z)
        return not xy2 <= self._max_xy2

    def _classify(self, time: float, s: HardwareState, commands_finite: bool) -> list[Fault]:
        """Every fault, named and valued (only when the screen found something)."""
        faults: list[Fault] = []
        bad = self._bad
        q, dq, tau = s.position, s.velocity, s.effort
        if not math.isfinite(float(q.sum() + dq.sum() + tau.sum())):
            np.logical_not(np.isfinite(q) & np.isfinite(dq) & np.isfinite(tau), out=bad)
            self._flag(faults, FaultKind.NON_FINITE, q, self._upper)
            return faults + list(self.injected.values())
        if not commands_finite:
            faults.append(Fault(FaultKind.NON_FINITE, "", float("nan"), float("nan")))
        np.less(q, self._lower, out=bad)
        if bad.any():
            self._flag(faults, FaultKind.POSITION_LIMIT, q, self._lower)
        np.greater(q, self._upper, out=bad)
        if bad.any():
            self._flag(faults, FaultKind.POSITION_LIMIT, q, self._upper)
        np.abs(dq, out=self._scratch)
        np.greater(self._scratch, self._vmax, out=bad)
        if bad.any():
            self._flag(faults, FaultKind.VELOCITY_LIMIT, dq, self._vmax)
        np.abs(tau, out=self._scratch)
        np.greater(self._scratch, self._tmax, out=bad)
        if bad.any():
            self._flag(faults, FaultKind.EFFORT_LIMIT, tau, self._tmax)
        if len(s.last_update):
            np.subtract(time, s.last_update, out=self._scratch)
            np.greater(self._scratch, self._timeout, out=bad)
            if bad.any():
                self._flag(faults, FaultKind.STALE_STATE, self._scratch,
                           np.full(len(bad), self._timeout))
        if self.spec.motor_faults and s.motor_fault.any():
            for i in np.flatnonzero(s.motor_fault):
                faults.append(Fault(FaultKind.MOTOR_FAULT, self.names[i], 1.0, 0.0))
        if self.spec.max_tilt is not None and s.has_imu:
            w, x, y, z = s.imu_orientation
            if not math.isfinite(w + x + y + z):
                faults.append(Fault(FaultKind.NON_FINITE, "imu", float("nan"), float("nan")))
            else:
                tilt = tilt_from_quaternion(w, x, y, z)
                if tilt > self.spec.max_tilt:
                    faults.append(Fault(FaultKind.TILT, "", tilt, self.spec.max_tilt))
        base = self._base
        if base is not None and (base.fall or base.free_fall):
            # Once fallen, the fault stays: a robot on the floor does not get up by itself.
            faults.append(Fault(FaultKind.FALL, "base", base.fall_value, base.fall_limit))
        if self.injected:
            faults += self.injected.values()
        return faults
