"""The mit_can driver on python-can's virtual interface against simulated motors."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import can
import numpy as np
import pytest

from bar.control.limits import JointLimits
from bar.errors import HardwareError
from bar.hardware.mit import MitCanHardware, MitCanHardwareSpec
from bar.hardware.mit.codec import Special

ROOT = Path(__file__).resolve().parents[2]
JOINTS = [JointLimits(f"j{i}", -1.5, 1.5, 8.0, 10.0, 100.0, 2.0) for i in range(4)]
MOTORS = [
    {"joint": "j0", "bus": "can0", "can_id": 1, "model": "DM8009", "zero_offset": 0.2},
    {"joint": "j1", "bus": "can0", "can_id": 2, "model": "AK80-9", "direction": -1},
    {"joint": "j2", "bus": "can1", "can_id": 1, "model": "MINI_CHEETAH", "gear_ratio": 2.0},
    {"joint": "j3", "bus": "can1", "can_id": 2, "model": "DM4340", "zero_offset": -0.4},
]


def make(**kw: object) -> MitCanHardware:
    spec = MitCanHardwareSpec.model_validate(
        {"interface": "virtual", "motors": MOTORS, "reply_timeout_ms": 40.0} | kw)
    return spec.create(JOINTS, ROOT)


@pytest.fixture
def hw() -> Iterator[MitCanHardware]:
    h = make()
    h.start()
    try:
        yield h
    finally:
        h.stop()


def pd(target: float, kp: float = 30.0, kd: float = 1.0) -> np.ndarray:
    cmd = np.zeros((4, 5))
    cmd[:, 0], cmd[:, 3], cmd[:, 4] = target, kp, kd
    return cmd


class Ticker:
    """Ticks read → write at about 500 Hz on the wall clock (the simulated motors' time)."""

    def __init__(self, hw: MitCanHardware) -> None:
        self.hw = hw
        self.t0 = time.monotonic()

    def until(self, cmd: np.ndarray, done: Callable[[], bool], timeout: float = 3.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            t = time.monotonic() - self.t0
            self.hw.read(t)
            if done():
                return True
            self.hw.write(cmd, t)
            time.sleep(0.002)
        return done()


def test_start_enters_motor_mode_and_the_joints_follow_commands(hw: MitCanHardware) -> None:
    assert hw.sim is not None
    assert sorted(hw.sim.enabled()) == ["j0", "j1", "j2", "j3"]
    tick = Ticker(hw)
    assert tick.until(pd(0.0), lambda: bool(np.all(hw.state.last_update > 0)))
    assert np.allclose(hw.state.position, 0.0, atol=1e-3)  # joint zero despite the offsets
    assert tick.until(pd(0.3), lambda: bool(np.allclose(hw.state.position, 0.3, atol=0.02)))
    # Each motor saw its own space: direction, offset, gear.
    assert hw.sim.motor("j0").position == pytest.approx(0.2 + 0.3, abs=0.03)
    assert hw.sim.motor("j1").position == pytest.approx(-0.3, abs=0.03)
    assert hw.sim.motor("j2").position == pytest.approx(0.6, abs=0.05)
    assert hw.sim.motor("j2").last_command[2] == pytest.approx(30.0 / 4, rel=0.01)
    assert not hw.state.motor_fault.any()
    c = hw.counters
    assert c.frames_received > 0 and c.unknown_id == c.bad_length == c.send_errors == 0


def test_a_silent_motor_at_start_is_named_and_nothing_is_left_enabled() -> None:
    h = make()
    assert h.sim is not None
    h.sim.motor("j2").silent = True
    with pytest.raises(HardwareError) as err:
        h.start()
    message = str(err.value)
    assert "1 of 4 motors did not answer" in message
    assert "j2 (can1 id 0x01 MINI_CHEETAH)" in message and "j0" not in message
    assert h.sim.enabled() == []
    assert not h.sim.running
    h.stop()  # idempotent after a failed start


def test_a_motor_in_an_error_state_at_start_is_refused() -> None:
    h = make()
    assert h.sim is not None
    h.sim.motor("j3").set_error(0x8)
    with pytest.raises(HardwareError, match=r"refusing to start: j3 .*reports overvoltage"):
        h.start()
    assert h.sim.enabled() == []


def test_a_motor_going_silent_mid_run_is_a_fault_naming_it(hw: MitCanHardware) -> None:
    assert hw.sim is not None
    tick = Ticker(hw)
    tick.until(pd(0.0), lambda: False, timeout=0.1)
    hw.sim.motor("j1").silent = True
    assert tick.until(pd(0.0), lambda: bool(hw.state.motor_fault[1]))
    assert "no reply for" in hw.state.motor_fault_message[1]
    assert not hw.state.motor_fault[[0, 2, 3]].any()
    assert hw.counters.missed_replies > 0 and hw.counters.fault_events == 1
    hw.sim.motor("j1").silent = False
    assert tick.until(pd(0.0), lambda: not hw.state.motor_fault[1])
    assert hw.state.motor_fault_message[1] == ""


def test_error_states_and_over_temperature_are_faults(hw: MitCanHardware) -> None:
    assert hw.sim is not None
    tick = Ticker(hw)
    hw.sim.motor("j3").set_error(0xA)
    hw.sim.motor("j1").set_error(2)
    assert tick.until(pd(0.0), lambda: bool(hw.state.motor_fault[[1, 3]].all()))
    assert hw.state.motor_fault_message[3] == "reports overcurrent (Damiao state 0xA)"
    assert hw.state.motor_fault_message[1] == "reports over-current (CubeMars error 2)"
    # Each change of a motor's fault is recorded once, naming joint, bus, id and model.
    events = [e.line() for e in hw.faults.history]
    assert "motor fault: j3 (can1 id 0x02 DM4340): reports overcurrent (Damiao state 0xA)" in events
    assert len([e for e in events if e.startswith("motor fault: j3")]) == 1
    hw.sim.motor("j0").overheat(85.0)  # above bar's 80 °C, below the firmware's trip
    assert tick.until(pd(0.0), lambda: bool(hw.state.motor_fault[0]))
    assert hw.state.motor_fault_message[0] == "temperature 85 °C, limit 80 °C"
    assert hw.sim.motor("j0").enabled
    hw.sim.motor("j0").overheat(105.0)  # the firmware trips and leaves motor mode
    assert tick.until(pd(0.0), lambda: "rotor over-temperature" in hw.state.motor_fault_message[0])
    assert not hw.sim.motor("j0").enabled
    with pytest.raises(ValueError, match="cannot report an error state"):
        hw.sim.motor("j2").set_error(1)


def test_stop_exits_motor_mode_on_every_motor() -> None:
    h = make()
    h.start()
    assert h.sim is not None and len(h.sim.enabled()) == 4
    h.stop()
    assert h.sim.enabled() == []
    assert h.exit_report == "exit motor mode sent to 4 motors; 4 confirmed"
    h.stop()
    h.read(1.0)
    h.write(pd(0.0), 1.0)  # after stop: ignored, no exception


def test_bad_frames_are_counted_and_the_driver_carries_on() -> None:
    hw = make(simulation={"process": False})  # a third sender joins python-can's virtual bus
    hw.start()
    tick = Ticker(hw)
    other = can.Bus(interface="virtual", channel=hw.channel_of("can0"))
    try:
        other.send(can.Message(arbitration_id=0x15, data=bytes(5), is_extended_id=False))
        other.send(can.Message(arbitration_id=0x33, data=bytes(8), is_extended_id=False))
        other.send(can.Message(arbitration_id=0x00, data=bytes([0x09]) + bytes(5),
                               is_extended_id=False))
        other.send(can.Message(arbitration_id=0x1234, data=bytes(8), is_extended_id=True))
        assert tick.until(pd(0.0), lambda: hw.counters.unknown_id >= 3)
    finally:
        other.shutdown()
        hw.stop()
    assert hw.counters.bad_length == 1
    assert hw.counters.unknown_id == 3
    can0 = hw.bus_counters()["can0"]
    assert (can0["bad_length"], can0["unknown_id"]) == (1, 3)
    assert not hw.state.motor_fault.any()


@pytest.mark.parametrize("kind", [Special.EXIT_MOTOR_MODE, Special.SET_ZERO])
def test_a_command_equal_to_a_special_frame_is_never_sent(hw: MitCanHardware,
                                                         kind: Special) -> None:
    assert hw.sim is not None
    tick = Ticker(hw)
    dm = hw.sim.motor("j3").motor.model  # DM4340, gear 1, direction 1
    t_count = 0xF00 | int(kind)
    torque = t_count * 2 * dm.torque_max / 4095 - dm.torque_max + 1e-3
    cmd = pd(0.0, kp=0.0, kd=0.0)
    # A joint command that maps to p = +max, v = +max, kp = 500, kd = 5, t → ...FF <kind>.
    cmd[3] = [dm.position_max + 0.4, dm.velocity_max, torque, 500.0, 5.0]
    tick.until(cmd, lambda: hw.counters.special_frame_collisions >= 20, timeout=2.0)
    assert hw.counters.special_frame_collisions >= 20
    assert hw.sim.motor("j3").enabled
    assert hw.sim.motor("j3").zero_sets == 0
    assert hw.sim.motor("j3").last_command[2] == pytest.approx(500.0)


def test_non_finite_commands_become_zero_torque(hw: MitCanHardware) -> None:
    assert hw.sim is not None
    cmd = pd(0.2)
    cmd[2, 0] = np.nan
    Ticker(hw).until(cmd, lambda: hw.counters.non_finite_commands >= 5)
    kp, kd, torque = hw.sim.motor("j2").last_command[2:]
    assert (kp, kd) == (0.0, 0.0)
    assert abs(torque) < 2 * 18.0 / 4095  # zero is not a count: the nearest one
    assert hw.sim.motor("j0").last_command[2] == pytest.approx(30.0, rel=0.01)


def test_a_bus_that_cannot_be_opened_is_a_clear_error() -> None:
    h = make(interface="socketcan", channels={"can1": {"interface": "virtual"}})
    with pytest.raises(HardwareError, match=r"cannot open CAN bus can0 \(interface socketcan"):
        h.start()
    assert h.sim is not None and h.sim.enabled() == []


SCRIPT = """
import atexit, os, signal, sys, time
from pathlib import Path
sys.path.insert(0, {tests!r})
from test_mit_can_driver import make
h = make()
atexit.register(lambda: print("enabled at exit:", h.sim.enabled(), flush=True))
h.start()
print("started:", sorted(h.sim.enabled()), flush=True)
if sys.argv[1] == "raise":
    raise RuntimeError("a bug somewhere")
time.sleep(30)
"""


@pytest.mark.parametrize("how", ["raise", "sigterm", "sighup"])
def test_an_exception_or_a_signal_anywhere_still_exits_motor_mode(how: str) -> None:
    code = textwrap.dedent(SCRIPT.format(tests=str(Path(__file__).parent)))
    proc = subprocess.Popen([sys.executable, "-c", code, how], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=ROOT,
                            env=os.environ | {"PYTHONPATH": str(ROOT)})
    assert proc.stdout is not None
    first = proc.stdout.readline()
    assert first.startswith("started: ['j0', 'j1', 'j2', 'j3']"), first + proc.stderr.read()
    if how != "raise":
        proc.send_signal(signal.SIGTERM if how == "sigterm" else signal.SIGHUP)
    out, err = proc.communicate(timeout=20)
    assert "enabled at exit: []" in out, out + err
    assert proc.returncode != 0


def test_the_firmware_watchdog_when_the_master_goes_quiet() -> None:
    h = make(simulation={"can_timeout_ms": 50.0})
    h.start()
    try:
        assert h.sim is not None
        tick = Ticker(h)
        assert tick.until(pd(0.2), lambda: bool(np.allclose(h.state.position, 0.2, atol=0.05)))
        time.sleep(0.3)  # the master stops talking: every motor's watchdog runs out
        assert h.sim.motor("j2").last_command[2] == 0.0  # Mini Cheetah: zero command, limp
        assert not h.sim.motor("j0").enabled  # Damiao: out of motor mode, state D
        msgs = h.state.motor_fault_message
        # At once every motor was silent too long; then their replies say what happened.
        lost = "reports communication lost (Damiao state 0xD)"
        assert tick.until(pd(0.2), lambda: msgs[0] == msgs[3] == lost
                          and not h.state.motor_fault[[1, 2]].any())
        assert h.sim.motor("j2").last_command[2] == pytest.approx(30.0 / 4, rel=0.01)
    finally:
        h.stop()


def test_the_motors_stay_answered_until_the_first_tick_and_its_state_is_fresh() -> None:
    # A watchdog much shorter than the pause below: only the keeper can keep them in motor mode.
    h = make(simulation={"can_timeout_ms": 60.0})
    h.start()
    try:
        assert h.sim is not None
        time.sleep(0.4)  # the caller is slow to tick (a collection, imports, printing)
        h.read(5.0)
        assert not h.state.motor_fault.any(), list(h.state.motor_fault_message)
        assert sorted(h.sim.enabled()) == ["j0", "j1", "j2", "j3"]
        assert np.all(h.state.last_update == 5.0)
        h.write(pd(0.0), 5.0)  # the loop's first write ends the keeper
        assert h._keeper is None
        h.read(6.0)  # the answers to that write
        time.sleep(0.4)  # a loop that stops ticking: now the watchdog does its job
        sent = h.counters.frames_sent
        h.read(7.0)  # ...and a read with no write since the last one asks once more
        assert h.counters.frames_sent == sent + 4
        assert np.all(h.state.last_update == 7.0)
        assert h.state.motor_fault_message[0] == "reports communication lost (Damiao state 0xD)"
    finally:
        h.stop()


def test_frames_are_counted_per_bus() -> None:
    h = make()
    h.start()
    try:
        tick = Ticker(h)
        tick.until(pd(0.0), lambda: h.counters.frames_received > 40)
    finally:
        h.stop()
    per_bus = h.bus_counters()
    assert sorted(per_bus) == ["can0", "can1"]
    assert sum(c["sent"] for c in per_bus.values()) == h.counters.frames_sent
    assert sum(c["received"] for c in per_bus.values()) == h.counters.frames_received
    assert sum(c["missed"] for c in per_bus.values()) == h.counters.missed_replies


def test_after_stop_the_firmware_processes_say_how_they_were_left() -> None:
    h = make()
    h.start()
    assert h.sim is not None and len(h.sim.enabled()) == 4
    h.sim.motor("j1").silent = True  # cannot be told to leave motor mode
    h.stop()
    assert h.sim.enabled() == ["j1"]
    assert "3 confirmed; no answer from j1" in h.exit_report
