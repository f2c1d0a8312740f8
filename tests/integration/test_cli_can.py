"""``bar can encode | decode | scan`` and ``bar joy``, through the real command line entry."""

from __future__ import annotations

from pathlib import Path

import pytest

from bar.cli.main import main
from bar.control.limits import JointLimits
from bar.hardware.mit import MitCanHardwareSpec, SimulatedMotors

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "configs" / "bar_lite_can.yaml"


def bar(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def test_encode(capsys: pytest.CaptureFixture[str]) -> None:
    assert bar(capsys, "can", "encode", "--model", "AK80-9") == (0, "7FFF7FF0000007FF\n", "")
    code, out, err = bar(capsys, "can", "encode", "--p", "-12.5", "--v", "-50", "--t", "-18",
                         "--ranges", "12.5,50,500,5,18")
    assert out == "0000000000000000\n"
    code, out, err = bar(capsys, "can", "encode", "--p", "12.5", "--v", "50", "--kp", "500",
                         "--kd", "5", "--t", "17.97", "--model", "AK80-9")
    assert out == "FFFEFFFFFFFFFFFB\n" and "special frame" in err
    code, out, err = bar(capsys, "can", "encode", "--kp", "900", "--model", "DM4310")
    assert code == 0 and "kp 900 is outside [0, 500] and is clamped" in err
    code, out, err = bar(capsys, "can", "encode", "--ranges", "12.5,50,x,5,18")
    assert code == 1 and "five positive numbers" in err
    code, out, err = bar(capsys, "can", "encode", "--model", "AK99")
    assert code == 1 and "unknown motor model 'AK99'" in err


def test_encode_needs_ranges() -> None:
    with pytest.raises(SystemExit) as exc:
        main(["can", "encode", "--p", "1"])
    assert exc.value.code == 2


def test_decode_each_reply_form(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = bar(capsys, "can", "decode", "05 80 00 7F F8 00", "--model", "MINI_CHEETAH")
    assert code == 0 and "id           0x05" in out and "position     +0.0002 rad" in out
    code, out, _ = bar(capsys, "can", "decode", "0xA3FFFF000FFF2939", "--model", "DM8009")
    assert "state        0xA overcurrent" in out and "velocity     -45.000 rad/s" in out
    assert "MOS temp     41 °C" in out and "rotor temp   57 °C" in out
    code, out, _ = bar(capsys, "can", "decode", "027FFF7FF7FFEC02", "--model", "AK10-9")
    assert "temperature  -20 °C" in out and "error        2 over-current" in out
    code, out, err = bar(capsys, "can", "decode", "027FFF7FF7FFEC02", "--ranges",
                         "12.5,50,500,5,18")
    assert code == 1 and "give --format damiao or --format cubemars" in err
    code, out, _ = bar(capsys, "can", "decode", "027FFF7FF7FFEC02", "--ranges",
                       "12.5,50,500,5,18", "--format", "cubemars")
    assert code == 0 and "over-current" in out
    code, out, err = bar(capsys, "can", "decode", "0102", "--model", "DM8009")
    assert code == 1 and "a reply is 6 or 8 bytes" in err
    code, out, err = bar(capsys, "can", "decode", "zz", "--model", "DM8009")
    assert code == 1 and "is not hex bytes" in err


def test_decode_a_command(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = bar(capsys, "can", "decode", "--command", "7FFF7FF0000007FF", "--model",
                       "AK80-9")
    assert "kp           +0.0000" in out and "(count 2047)" in out
    code, out, _ = bar(capsys, "can", "decode", "--command", "FFFFFFFFFFFFFFFE", "--model",
                       "AK80-9")
    assert code == 0 and "special frame: set zero" in out


def test_scan_a_robot_file_on_simulated_motors(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = bar(capsys, "can", "scan", str(CONFIG), "--ids", "1-2")
    assert code == 0, out + err
    assert "can0 (virtual, simulated motors, 1,000,000 bit/s): 6 ids answered" in out
    assert ("id 0x01 answered on 0x11: " in out and "(Damiao form: state disabled)  "
            "[left_hip_pitch, DM10010L]" in out)
    assert "(CubeMars form: 30 °C, no error)  [left_hip_yaw, AK10-9]" in out
    assert "can3 (virtual, simulated motors, 1,000,000 bit/s): 5 ids answered" in out


def test_scan_a_bus_by_channel(capsys: pytest.CaptureFixture[str]) -> None:
    joints = [JointLimits("a", -1, 1, 5, 5, 100, 2), JointLimits("b", -1, 1, 5, 5, 100, 2)]
    spec = MitCanHardwareSpec(interface="virtual", motors=[
        {"joint": "a", "bus": "x", "can_id": 3, "model": "MINI_CHEETAH"},
        {"joint": "b", "bus": "x", "can_id": 9, "model": "DM4310", "reply_id": 0x30}])
    motors, _ = spec.resolve(joints)
    sim = SimulatedMotors(motors, {"x": "bar-test-scan"})
    sim.start()
    try:
        code, out, _ = bar(capsys, "can", "scan", "--interface", "virtual", "--channel",
                           "bar-test-scan", "--ids", "1-10", "--timeout-ms", "10")
    finally:
        sim.stop()
    assert code == 0
    assert "2 of 10 ids answered" in out
    assert "id 0x03 answered on 0x00: 03 " in out and "6-byte form" in out
    assert "id 0x09 answered on 0x30: 09 " in out and "Damiao form: state disabled" in out
    code, out, err = bar(capsys, "can", "scan", "--interface", "virtual", "--channel",
                         "bar-test-nobody", "--ids", "1-3", "--timeout-ms", "5")
    assert code == 1 and "0 of 3 ids answered" in out
    code, out, err = bar(capsys, "can", "scan", "--ids", "0-3", "--channel", "x")
    assert code == 1 and "ids are 1..0x7FF" in err
    code, out, err = bar(capsys, "can", "scan", "--interface", "socketcan", "--channel",
                         "nocan7")
    assert code == 1 and "cannot open CAN bus nocan7 (interface socketcan" in err


def test_bar_joy_without_evdev_says_so(capsys: pytest.CaptureFixture[str]) -> None:
    try:
        import evdev  # noqa: F401
    except ImportError:
        code, _, err = bar(capsys, "joy")
        assert code == 1 and "pip install 'bar[gamepad]'" in err
    else:
        pytest.skip("evdev is installed here")
