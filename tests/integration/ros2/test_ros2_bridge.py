"""bar on a real ROS 2 graph: a plain rclpy node in another process talks to the stack."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("rclpy", reason="needs the ros2 extra: pip install 'bar[ros2]'")

from bar.config import load_config
from bar.config.ros2_spec import Ros2Spec
from bar.msgs import Twist
from bar.ros2.bridge import Ros2Bridge
from bar.ros2.env import ros_environment
from bar.runtime import ControlLoop, build_stack

ROOT = Path(__file__).resolve().parents[3]
CLIENT = Path(__file__).with_name("ros_client.py")
BAR = [sys.executable, "-m", "bar.cli.main"]


def _domain() -> int:
    """A ROS domain of this test run's own, so parallel runs on the machine do not meet."""
    return 100 + os.getpid() % 100


def _findings(client: subprocess.Popen[str]) -> list[dict[str, Any]]:
    out, err = client.communicate(timeout=180)
    assert client.returncode == 0, err
    return [json.loads(line) for line in out.splitlines() if line.startswith("{")]


def test_a_ros2_node_sees_joint_states_calls_damp_and_loads_with_joy(tmp_path: Path) -> None:
    domain = _domain()
    env = ros_environment(domain_id=domain)
    sim = subprocess.Popen(
        [*BAR, "sim", "configs/bar_lite.yaml", "--ros2", "--realtime", "--quiet",
         "--script", "170:quit", "--summary", str(tmp_path / "summary.json")],
        cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        client = subprocess.Popen([sys.executable, str(CLIENT), "operator"], cwd=ROOT, env=env,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        findings = _findings(client)
    finally:
        sim.send_signal(signal.SIGINT)
        sim_out, _ = sim.communicate(timeout=60)
    found = {k: v for f in findings for k, v in f.items()}
    assert "error" not in found, (findings, sim_out)
    robot = load_config(ROOT / "configs/bar_lite.yaml").robot
    assert found["joint_states"] == list(robot.joint_names)
    assert found["positions"] == len(robot.joint_names)
    assert found["stamp"] > 1_600_000_000  # on the real epoch, not sim time from 0
    assert found["mode"]["mode"] == "zero_torque"
    assert found["damp"] == {"success": True, "message": "damp: zero_torque → damping"}
    assert found["damp_again"]["success"] is False
    assert "refused" in found["damp_again"]["message"]
    assert found["mode_after_damp"]["mode"] == "damping"
    assert found["mode_after_damp"]["controller"] == "damping_controller"
    assert found["mode_after_joy"]["mode"] == "standby", sim_out
    summary = json.loads((tmp_path / "summary.json").read_text())
    causes = [(t["to"], t["cause"]) for t in summary["transitions"]]
    assert ("damping", "trigger") in causes
    assert ("standby", "joy") in causes, causes


def test_cmd_vel_from_ros2_arrives_on_the_bus_as_a_bar_twist() -> None:
    domain = _domain() + 1
    loaded = load_config(ROOT / "configs/bar_lite.yaml")
    stack = build_stack(loaded)
    loop = ControlLoop(stack)
    loop.start()
    got: list[Twist] = []
    arrived = threading.Event()

    def keep(msg: Twist) -> None:
        got.append(msg)
        arrived.set()

    stack.bus.subscribe("/cmd_vel", keep)
    bridge = Ros2Bridge(stack, Ros2Spec(domain_id=domain)).open()
    env = ros_environment(domain_id=domain)
    client = subprocess.Popen([sys.executable, str(CLIENT), "cmd_vel"], cwd=ROOT, env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 90
        while not arrived.wait(0.1):
            assert time.monotonic() < deadline and client.poll() is None, "no /cmd_vel"
        deadline = time.monotonic() + 30
        while bridge.rejected["/cmd_vel"] == 0:  # the NaN twist of the same burst
            assert time.monotonic() < deadline, "the non-finite twist was not counted"
            time.sleep(0.05)
    finally:
        client.kill()
        client.communicate()
        bridge.close()
        loop.stop()
    twist = got[0]
    assert isinstance(twist, Twist)
    np.testing.assert_allclose(twist.linear, [0.5, -0.1, 0.0])
    np.testing.assert_allclose(twist.angular, [0.0, 0.0, 0.3])
    assert all(np.isfinite(t.linear).all() for t in got)
