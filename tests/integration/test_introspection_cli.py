"""`bar status`, `bar controllers`, `bar hardware interfaces`, `bar topic echo` against a
running `bar sim --transport` (a second process, real Zenoh on loopback).

The commands run through ``bar.cli.main.main`` in the test process (a second interpreter
per command would spend seconds importing bar each time); the stack is the other process.
"""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from policy_helpers import free_port, robot_file

from bar.cli.main import main
from bar.config import load_config

ROOT = Path(__file__).resolve().parents[2]
BAR = [sys.executable, "-m", "bar.cli.main"]
WAIT_S = 90.0


class Sim:
    """A running bar sim and a way to run bar commands against it."""

    def __init__(self, config: Path, process: subprocess.Popen[str]) -> None:
        self.config = config
        self.process = process

    def bar(self, *args: str, timeout: str = "20") -> subprocess.CompletedProcess[str]:
        out, err = io.StringIO(), io.StringIO()
        argv = [*args, "--config", str(self.config), "--timeout", timeout]
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main(argv)
        return subprocess.CompletedProcess(argv, code, out.getvalue(), err.getvalue())

    def json(self, *args: str) -> object:
        done = self.bar(*args, "--format", "json")
        assert done.returncode == 0, done.stdout + done.stderr
        return json.loads(done.stdout)


@pytest.fixture(scope="module")
def sim(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Sim]:
    tmp = tmp_path_factory.mktemp("introspect")
    config = robot_file(tmp, free_port())
    config.write_text(config.read_text().replace(
        "mode_manager:\n", "mode_manager:\n  manual_switching: true\n", 1))
    process = subprocess.Popen(
        [*BAR, "sim", str(config), "--transport", "--realtime", "--quiet", "--runner", "none",
         "--script", "170:quit"],
        cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    s = Sim(config, process)
    try:
        deadline = time.monotonic() + WAIT_S
        while s.bar("status").returncode != 0:
            assert process.poll() is None, process.communicate()[0]
            assert time.monotonic() < deadline, "bar sim --transport never answered bar status"
            time.sleep(0.5)
        yield s
    finally:
        process.terminate()
        process.communicate(timeout=60)


def test_status_reports_mode_controller_rates_faults_and_uptime(sim: Sim) -> None:
    status = sim.json("status")
    assert isinstance(status, dict)
    assert status["robot"] == "bar_lite"
    assert status["mode"] == "zero_torque"
    assert status["controller"] == "zero_torque_controller"
    assert status["active_controllers"] == ["joint_state_broadcaster", "zero_torque_controller"]
    assert status["rates"]["update_rate_hz"] == 500
    assert status["rates"]["measured_hz"] > 0
    assert status["safety_ok"] is True and status["faults"] == []
    assert status["uptime_s"] > 0 and status["ticks"] > 0
    text = sim.bar("status")
    assert "mode:        zero_torque" in text.stdout


def test_controllers_list_has_list_controllers_columns(sim: Sim) -> None:
    rows = sim.json("controllers", "list")
    assert isinstance(rows, list)
    by_name = {r["name"]: r for r in rows}
    loaded = load_config(sim.config)
    assert sorted(by_name) == sorted(loaded.config.controller_manager.controllers)
    joints = loaded.robot.joint_names
    zero = by_name["zero_torque_controller"]
    assert zero["type"] == "bar/ZeroTorqueController" and zero["state"] == "active"
    assert len(zero["claimed_interfaces"]) == 5 * len(joints)
    damping = by_name["damping_controller"]
    assert damping["state"] == "inactive" and damping["claimed_interfaces"] == []
    assert len(damping["required_command_interfaces"]) == 5 * len(joints)
    assert f"{joints[0]}/position" in damping["required_state_interfaces"]
    assert damping["update_rate"] == 500
    assert damping["fallback_controllers"] == ["zero_torque_controller"]
    header = sim.bar("controllers", "list").stdout.splitlines()[0].split()
    assert header[:3] == ["name", "type", "state"]


def test_hardware_interfaces_list_every_joint_and_who_claims_it(sim: Sim) -> None:
    data = sim.json("hardware", "interfaces")
    assert isinstance(data, dict)
    joints = load_config(sim.config).robot.joint_names
    commands = {i["name"]: i for i in data["command_interfaces"]}
    assert len(commands) == 5 * len(joints)
    assert commands[f"{joints[0]}/stiffness"]["claimed_by"] == "zero_torque_controller"
    assert len(data["state_interfaces"]) == 3 * len(joints)
    text = sim.bar("hardware", "interfaces").stdout
    assert f"\t{joints[0]}/position [available] [claimed by zero_torque_controller]" in text


def test_topic_echo_prints_joint_states_with_every_joint(sim: Sim) -> None:
    done = sim.bar("topic", "echo", "/lite/joint_states", "--count", "3")
    assert done.returncode == 0, done.stderr
    lines = [json.loads(line) for line in done.stdout.splitlines()]
    assert len(lines) == 3
    assert lines[0]["name"] == list(load_config(sim.config).robot.joint_names)
    assert lines[1]["header"]["stamp"]["sec"] * 10**9 + lines[1]["header"]["stamp"]["nsec"] > \
        lines[0]["header"]["stamp"]["sec"] * 10**9 + lines[0]["header"]["stamp"]["nsec"]


def test_topic_echo_of_a_topic_the_stack_does_not_send_says_which_it_sends(sim: Sim) -> None:
    done = sim.bar("topic", "echo", "/nothing", timeout="2")
    assert done.returncode == 1
    assert "nothing on /nothing" in done.stderr and "/lite/joint_states" in done.stderr
    assert "Traceback" not in done.stderr


def test_switch_goes_through_the_chart_and_its_rules(sim: Sim) -> None:
    # A mode controller becomes the chart's intent: damping_controller from zero_torque is DAMP.
    done = sim.bar("controllers", "switch", "--activate", "damping_controller")
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.strip() == "through the chart as DAMP: damp: zero_torque → damping"
    # The chart's guards still decide: START_REMOTE needs standby finished.
    done = sim.bar("controllers", "switch", "--activate", "remote_policy_controller")
    assert done.returncode == 1
    assert "refused" in done.stdout
    assert sim.json("status")["mode"] == "damping"  # type: ignore[index]
    # The running mode controller cannot just be switched off.
    done = sim.bar("controllers", "switch", "--deactivate", "damping_controller")
    assert done.returncode == 1 and "run by the chart" in done.stdout
    # Controllers outside the chart go through the manager.
    done = sim.bar("controllers", "switch", "--deactivate", "joint_state_broadcaster",
                   "--strict")
    assert done.returncode == 0, done.stdout
    rows = {r["name"]: r for r in sim.json("controllers", "list")}  # type: ignore[union-attr]
    assert rows["joint_state_broadcaster"]["state"] == "inactive"
    done = sim.bar("controllers", "switch", "--activate", "joint_state_broadcaster")
    assert done.returncode == 0, done.stdout
    done = sim.bar("controllers", "switch", "--activate", "no_such_controller", "--strict")
    assert done.returncode == 1 and "no controller no_such_controller" in done.stdout
