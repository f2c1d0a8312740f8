"""SafetyMonitor: every fault kind, the status it reports, and when it publishes."""

from __future__ import annotations

import math

import pytest

from bar.control import JointLimits
from bar.hardware.base import HardwareState
from bar.msgs import FaultKind, SafetyStatus
from bar.safety import SafetyMonitor, SafetySpec, tilt_from_quaternion
from bar.topics import SAFETY_STATUS
from bar.transport import Bus, latched, reliable

NAMES = ("hip", "knee", "ankle")
LIMITS = [
    JointLimits("hip", -1.0, 1.0, 10.0, 50.0, 100.0, 5.0),
    JointLimits("knee", 0.0, 2.0, 20.0, 80.0, 100.0, 5.0),
    JointLimits("ankle", -0.5, 0.5, 30.0, 20.0, 100.0, 5.0),
]
MARGIN = 0.1


def quat_about(axis: tuple[float, float, float], angle: float) -> tuple[float, ...]:
    """(w, x, y, z) of a rotation by ``angle`` about the unit vector ``axis``."""
    s = math.sin(angle / 2)
    return (math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s)


def quat_mul(a: tuple[float, ...], b: tuple[float, ...]) -> tuple[float, ...]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


@pytest.fixture
def bus() -> Bus:
    return Bus()


def make(bus: Bus, **spec: object) -> SafetyMonitor:
    return SafetyMonitor(SafetySpec(position_margin=MARGIN, **spec), LIMITS, bus)


def fresh_state(t: float = 0.0) -> HardwareState:
    s = HardwareState.zeros(len(NAMES))
    s.position[:] = [0.0, 1.0, 0.0]
    s.last_update.fill(t)
    return s


def only_fault(status: SafetyStatus):  # type: ignore[no-untyped-def]
    assert not status.ok
    assert len(status.faults) == 1, status.faults
    return status.faults[0]


# ---------------------------------------------------------------------------- tilt
@pytest.mark.parametrize("angle", [0.0, 0.1, 0.5, 1.0, math.pi / 2, 2.5, math.pi])
@pytest.mark.parametrize("axis", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0),
                                  (math.sqrt(0.5), math.sqrt(0.5), 0.0)])
def test_tilt_from_quaternion_is_the_rotation_angle_about_a_horizontal_axis(
    axis: tuple[float, float, float], angle: float
) -> None:
    assert tilt_from_quaternion(*quat_about(axis, angle)) == pytest.approx(angle, abs=1e-7)


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.0, math.pi])
def test_tilt_from_quaternion_ignores_yaw(yaw: float) -> None:
    assert tilt_from_quaternion(*quat_about((0.0, 0.0, 1.0), yaw)) == pytest.approx(0, abs=1e-7)
    pitched_then_yawed = quat_mul(quat_about((0.0, 0.0, 1.0), yaw),
                                  quat_about((0.0, 1.0, 0.0), 0.4))
    assert tilt_from_quaternion(*pitched_then_yawed) == pytest.approx(0.4, abs=1e-7)


def test_tilt_fault_from_the_imu_quaternion(bus: Bus) -> None:
    monitor = make(bus, max_tilt=0.8)
    s = fresh_state()
    s.imu_orientation[:] = quat_about((1.0, 0.0, 0.0), 0.7)
    assert monitor.check(0.0, s).ok
    s.imu_orientation[:] = quat_about((1.0, 0.0, 0.0), 0.9)
    status = monitor.check(0.002, s)
    fault = only_fault(status)
    assert fault.kind is FaultKind.TILT
    assert fault.value == pytest.approx(0.9)
    assert fault.limit == pytest.approx(0.8)
    assert "tilt" in status.message


def test_tilt_is_unchecked_when_max_tilt_is_null_or_without_imu(bus: Bus) -> None:
    s = fresh_state()
    s.imu_orientation[:] = quat_about((1.0, 0.0, 0.0), 2.0)
    assert make(bus, max_tilt=None).check(0.0, s).ok
    s.has_imu = False
    assert make(Bus(), max_tilt=0.8).check(0.0, s).ok


def test_non_finite_imu_quaternion_is_a_fault(bus: Bus) -> None:
    s = fresh_state()
    s.imu_orientation[:] = [math.nan, 0.0, 0.0, 0.0]
    fault = only_fault(make(bus).check(0.0, s))
    assert fault.kind is FaultKind.NON_FINITE
    assert fault.joint == "imu"


# ------------------------------------------------------------------------ position
@pytest.mark.parametrize("joint,value,limit", [
    (0, 1.0 + MARGIN + 0.01, 1.0 + MARGIN),
    (0, -1.0 - MARGIN - 0.01, -1.0 - MARGIN),
    (1, 2.0 + MARGIN + 0.5, 2.0 + MARGIN),
    (2, -0.5 - MARGIN - 1e-3, -0.5 - MARGIN),
])
def test_position_past_limit_and_margin_is_a_fault_naming_joint_and_value(
    bus: Bus, joint: int, value: float, limit: float
) -> None:
    s = fresh_state()
    s.position[joint] = value
    status = make(bus).check(0.0, s)
    fault = only_fault(status)
    assert fault.kind is FaultKind.POSITION_LIMIT
    assert fault.joint == NAMES[joint]
    assert fault.value == pytest.approx(value)
    assert fault.limit == pytest.approx(limit)
    assert NAMES[joint] in status.message and "position_limit" in status.message


@pytest.mark.parametrize("joint,value", [(0, 1.0 + MARGIN - 0.01), (0, -1.0 - MARGIN + 0.01),
                                         (1, -MARGIN + 0.01), (2, 0.5 + MARGIN / 2)])
def test_position_past_limit_but_within_margin_is_ok(bus: Bus, joint: int, value: float) -> None:
    s = fresh_state()
    s.position[joint] = value
    assert make(bus).check(0.0, s).ok


def test_every_joint_past_its_limit_is_listed(bus: Bus) -> None:
    s = fresh_state()
    s.position[:] = [5.0, -3.0, 0.0]
    status = make(bus).check(0.0, s)
    assert [(f.kind, f.joint) for f in status.faults] == [
        (FaultKind.POSITION_LIMIT, "knee"), (FaultKind.POSITION_LIMIT, "hip")]


# ------------------------------------------------------------------ velocity, effort
def test_velocity_over_limit_times_factor_is_a_fault(bus: Bus) -> None:
    monitor = make(bus, velocity_factor=1.5)
    s = fresh_state()
    s.velocity[1] = -29.0  # knee limit 20 × 1.5 = 30
    assert monitor.check(0.0, s).ok
    s.velocity[1] = -31.0
    fault = only_fault(monitor.check(0.002, s))
    assert (fault.kind, fault.joint) == (FaultKind.VELOCITY_LIMIT, "knee")
    assert fault.value == pytest.approx(-31.0)
    assert fault.limit == pytest.approx(30.0)


def test_effort_over_limit_is_a_fault(bus: Bus) -> None:
    monitor = make(bus)
    s = fresh_state()
    s.effort[2] = 19.9
    assert monitor.check(0.0, s).ok
    s.effort[2] = 20.5
    fault = only_fault(monitor.check(0.002, s))
    assert (fault.kind, fault.joint) == (FaultKind.EFFORT_LIMIT, "ankle")
    assert fault.value == pytest.approx(20.5)
    assert fault.limit == pytest.approx(20.0)


# ------------------------------------------------------------------------- stale
def test_state_older_than_the_timeout_is_stale(bus: Bus) -> None:
    monitor = make(bus, state_timeout_ms=50.0)
    s = fresh_state(t=1.0)
    assert monitor.check(1.049, s).ok
    s.last_update[:] = [1.2, 1.0, 1.2]  # the knee stopped answering at 1.0 s
    fault = only_fault(monitor.check(1.2, s))
    assert (fault.kind, fault.joint) == (FaultKind.STALE_STATE, "knee")
    assert fault.value == pytest.approx(0.2)
    assert fault.limit == pytest.approx(0.05)


def test_state_never_refreshed_is_stale(bus: Bus) -> None:
    s = fresh_state(t=0.0)
    status = make(bus).check(0.5, s)
    assert [(f.kind, f.joint) for f in status.faults] == [
        (FaultKind.STALE_STATE, n) for n in NAMES]


# ---------------------------------------------------------------------- non-finite
@pytest.mark.parametrize("field", ["position", "velocity", "effort"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_measured_state_is_a_fault_on_that_joint(
    bus: Bus, field: str, bad: float
) -> None:
    s = fresh_state()
    getattr(s, field)[1] = bad
    status = make(bus).check(0.0, s)
    fault = only_fault(status)
    assert (fault.kind, fault.joint) == (FaultKind.NON_FINITE, "knee")
    assert "non_finite on knee" in status.message


def test_non_finite_commands_flag_is_a_fault(bus: Bus) -> None:
    monitor = make(bus)
    s = fresh_state()
    assert monitor.check(0.0, s, commands_finite=True).ok
    fault = only_fault(monitor.check(0.002, s, commands_finite=False))
    assert fault.kind is FaultKind.NON_FINITE
    assert fault.joint == ""


# --------------------------------------------------------------- motor, injected
def test_motor_fault_flag_is_a_fault_when_enabled(bus: Bus) -> None:
    s = fresh_state()
    s.motor_fault[2] = True
    fault = only_fault(make(bus).check(0.0, s))
    assert (fault.kind, fault.joint) == (FaultKind.MOTOR_FAULT, "ankle")
    assert make(Bus(), motor_faults=False).check(0.0, s).ok


def test_injected_fault_lasts_until_cleared(bus: Bus) -> None:
    monitor = make(bus)
    s = fresh_state()
    monitor.inject("tilt")
    monitor.inject("operator_estop", joint="knee")
    status = monitor.check(0.0, s)
    assert [(f.kind, f.joint) for f in status.faults] == [
        (FaultKind.TILT, ""), (FaultKind.INJECTED, "knee")]
    assert not monitor.check(0.002, s).ok
    monitor.clear_injected("tilt")
    assert [f.kind for f in monitor.check(0.004, s).faults] == [FaultKind.INJECTED]
    monitor.clear_injected()
    assert monitor.check(0.006, s).ok


def test_message_lists_the_first_four_faults_and_counts_the_rest(bus: Bus) -> None:
    monitor = make(bus)
    s = fresh_state()
    s.position[:] = [9.0, 9.0, 9.0]
    s.velocity[:] = [99.0, 99.0, 0.0]
    status = monitor.check(0.0, s)
    assert len(status.faults) == 5
    assert status.message.count(";") == 4
    assert status.message.endswith("and 1 more")
    assert status.header.stamp == 0.0


def test_fault_count_counts_transitions_from_ok_to_fault(bus: Bus) -> None:
    monitor = make(bus)
    s = fresh_state()
    for t, knee in enumerate([1.0, 9.0, 9.0, 1.0, 9.0, 1.0]):
        s.position[1] = knee
        monitor.check(t * 0.002, s)
    assert monitor.fault_count == 2


# --------------------------------------------------------------------- ok path
def test_ok_path_returns_the_same_status_object(bus: Bus) -> None:
    monitor = make(bus)
    s = fresh_state()
    first = monitor.check(0.0, s)
    assert first.ok and first.faults == [] and first.message == "ok"
    for i in range(1, 50):
        s.position[0] = 0.01 * i
        s.last_update.fill(i * 0.002)
        assert monitor.check(i * 0.002, s) is first
    s.position[0] = 5.0
    s.last_update.fill(0.2)
    faulted = monitor.check(0.2, s)
    s.position[0] = 0.0
    assert faulted is not first and not faulted.ok
    assert monitor.check(0.202, s) is first
    assert monitor.status is first


# ------------------------------------------------------------------- publishing
def test_publishes_on_change_and_at_publish_rate(bus: Bus) -> None:
    monitor = make(bus, publish_rate_hz=10.0)
    got: list[SafetyStatus] = []
    stamps: list[float] = []
    bus.subscribe(SAFETY_STATUS.name, lambda m: (got.append(m), stamps.append(m.header.stamp)),
                  reliable(100))
    s = fresh_state()
    ticks = 500  # 1 s at 500 Hz, all ok
    for i in range(ticks):
        s.last_update.fill(i * 0.002)
        monitor.check(i * 0.002, s)
    assert len(got) == 10  # 10 Hz, the first one at t = 0
    assert all(m.ok for m in got)
    assert stamps == pytest.approx([0.1 * k for k in range(10)], abs=0.003)

    got.clear()
    s.last_update.fill(1.0)
    s.position[0] = 5.0
    monitor.check(1.0, s)  # ok → fault: published at once
    assert len(got) == 1 and not got[0].ok
    monitor.check(1.002, s)  # the same fault: not again until the period is up
    assert len(got) == 1
    s.position[1] = 9.0
    monitor.check(1.004, s)  # a new fault joins: published at once
    assert len(got) == 2 and [f.joint for f in got[1].faults] == ["hip", "knee"]
    s.position[:2] = [0.0, 1.0]
    monitor.check(1.006, s)  # fault → ok: published at once
    assert len(got) == 3 and got[2].ok


def test_status_is_latched_for_late_subscribers(bus: Bus) -> None:
    monitor = make(bus)
    s = fresh_state()
    s.effort[0] = 99.0
    monitor.check(0.0, s)
    late: list[SafetyStatus] = []
    bus.subscribe(SAFETY_STATUS.name, late.append, latched())
    assert len(late) == 1
    assert not late[0].ok and late[0].faults[0].kind is FaultKind.EFFORT_LIMIT
    assert bus.latest(SAFETY_STATUS.name) is late[0]
