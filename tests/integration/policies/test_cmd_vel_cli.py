"""``bar mode cmd_vel VX VY WZ`` reaches a live stack over Zenoh and reports the clamped command.

bar_lite on mock hardware with its own bridge on a free loopback port; the loop ticks in
simulated time in this thread while the real ``bar mode`` runs as a subprocess.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path

from bar.hardware import MockHardware, MockHardwareSpec
from bar.runtime import ControlLoop, build_stack
from bar.runtime.script import ScriptError, parse_script
from bar.transport.zenoh_bridge import ZenohBridge
from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[3]
BAR = [sys.executable, "-m", "bar.cli.main"]


def test_bar_mode_cmd_vel_sets_the_command_clamped_to_the_ranges() -> None:
    report = validate_path(ROOT / "configs/bar_lite.yaml")
    assert report.loaded is not None, report.problems
    loaded = report.loaded
    robot = loaded.robot
    hw = MockHardware(MockHardwareSpec(), robot.joint_names,
                      [j.effort_limit for j in robot.joints])
    stack = build_stack(loaded, hardware=hw, chart=report.chart)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    spec = loaded.config.transport.model_copy(update={"listen": [endpoint]})
    loop = ControlLoop(stack)
    loop.start()
    bridge = ZenohBridge.for_stack(stack.bus, spec).open()
    try:
        mode = subprocess.Popen([*BAR, "mode", "cmd_vel", "2.0", "-0.1", "0.25", "--connect",
                                 endpoint, "--robot", robot.name, "--timeout", "30"],
                                cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True)
        deadline = time.monotonic() + 60
        while mode.poll() is None:
            assert time.monotonic() < deadline
            for _ in range(10):
                loop.tick()
            time.sleep(0.002)
        out, err = mode.communicate()
    finally:
        bridge.close()
        loop.stop()
    assert mode.returncode == 0, out + err
    # bar_lite's demo policy has no command ranges: vx is clamped to the slow 0.5 m/s.
    assert "velocity command 0.5 -0.1 0.25 (clamped from 2 -0.1 0.25)" in out
    assert stack.mode_manager.velocity.command.tolist() == [0.5, -0.1, 0.25]


def test_bar_mode_cmd_vel_needs_three_numbers() -> None:
    done = subprocess.run([*BAR, "mode", "cmd_vel", "0.5", "--connect", "tcp/127.0.0.1:1"],
                          cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert done.returncode == 1
    assert "cmd_vel needs three numbers" in done.stderr and "Traceback" not in done.stderr


def test_a_script_entry_requests_a_velocity_and_a_bad_one_is_located() -> None:
    (event,) = parse_script("5:cmd_vel:0.5:0:-0.2")
    assert event.action == "cmd_vel" and event.velocity == (0.5, 0.0, -0.2)
    assert str(event) == "5:cmd_vel:0.5:0:-0.2"
    for bad in ("5:cmd_vel:0.5:0", "5:cmd_vel:a:0:0", "5:cmd_vel:nan:0:0"):
        try:
            parse_script(bad)
        except ScriptError as exc:
            assert repr(bad) in str(exc) and "cmd_vel:VX:VY:WZ" in str(exc)
        else:
            raise AssertionError(f"{bad} was accepted")
