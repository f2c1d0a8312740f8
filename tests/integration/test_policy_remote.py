"""The remote tier for real: bar_lite in MuJoCo, `bar policy run` in a second process, Zenoh.

Runner up → the arms follow its commands; runner killed → the stale policy within
stale_command_timeout_ms plus one tick of control time; runner restarted → commands
resume. `bar mode` reaches the running stack; a runner publishing another joint order is
rejected while the robot keeps a safe command.
"""

from __future__ import annotations

import json
import signal
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from policy_helpers import BAR, ROOT, WAIT_S, free_port, robot_file, start_runner

from bar.control import DAMPING, POSITION, STIFFNESS
from bar.controllers import RemotePolicyController
from bar.runtime import ControlLoop, build_stack
from bar.runtime.lockstep import RemoteLockstep
from bar.runtime.remote_runner import lockstep_over
from bar.runtime.runner import alive_name
from bar.topics import CONTROL_MODE, IMU, JOINT_STATES, VELOCITY_COMMAND
from bar.transport.zenoh_bridge import ZenohBridge
from bar.validation import validate_path

CONTROLLER = "remote_policy_controller"
ALIVE = alive_name(CONTROLLER)


@dataclass
class Rig:
    config: Path
    endpoint: str
    loop: ControlLoop
    bridge: ZenohBridge
    remote: RemotePolicyController
    lockstep: RemoteLockstep

    def tick(self, seconds: float) -> list[np.ndarray]:
        """Tick ``seconds`` of control time; the commands written each tick."""
        out = []
        for _ in range(round(seconds * self.loop.stack.update_rate)):
            self.loop.tick()
            out.append(self.loop.stack.manager.table.commands.copy())
        return out

    def intent(self, name: str) -> None:
        result = self.loop.stack.mode_manager.trigger(name)
        assert result.success, result.message

    def runner_up(self, process: subprocess.Popen[str]) -> None:
        deadline = time.monotonic() + WAIT_S
        while not self.bridge.wait_alive(ALIVE, 0.1):
            assert process.poll() is None, process.communicate()[0]
            assert time.monotonic() < deadline, "the runner did not come up"


@pytest.fixture
def rig(tmp_path: Path) -> Iterator[Rig]:
    port = free_port()
    config = robot_file(tmp_path, port)
    report = validate_path(config)
    assert report.loaded is not None and report.chart is not None, report.problems
    stack = build_stack(report.loaded, chart=report.chart)
    loop = ControlLoop(stack)
    bridge = ZenohBridge.for_stack(stack.bus, report.loaded.config.transport).open()
    bridge.watch_alive(ALIVE)
    remote = stack.manager.controller(CONTROLLER)
    assert isinstance(remote, RemotePolicyController)
    # As bar sim wires it: the bridge resends the runner's inputs while an answer is late.
    inputs = (IMU.name, CONTROL_MODE.name, VELOCITY_COMMAND.name, JOINT_STATES.name)
    lockstep = lockstep_over(loop, bridge, CONTROLLER, 0.02, inputs,
                             lambda: bridge.is_alive(ALIVE))
    loop.start()
    r = Rig(config, f"tcp/127.0.0.1:{port}", loop, bridge, remote, lockstep)
    try:
        yield r
    finally:
        lockstep.close()
        bridge.close()
        loop.stop()


def to_remote(rig: Rig) -> None:
    rig.intent("damp")
    rig.intent("load")
    rig.tick(4.1)
    rig.intent("start_remote")


def test_runner_up_killed_restarted(rig: Rig) -> None:
    runner = start_runner(rig.config)
    try:
        rig.runner_up(runner)
        to_remote(rig)
        commands = rig.tick(2.0)
        remote = rig.remote
        assert remote.accepted > 0 and remote.rejected == 0
        assert rig.lockstep.stats.waits > 0  # the control clock waited for the runner
        i = rig.loop.stack.manager.table.joint_names.index("left_shoulder_pitch")
        pitch = np.array([c[i, POSITION] for c in commands])
        assert pitch.max() - pitch.min() > 0.6  # the demo swings ±0.4 rad: it moves
        passive = [k for k, c in enumerate(commands) if c[i, STIFFNESS] != 80.0]
        # The lockstep gives up on an answer after a bound of wall time (1 s) that a loaded
        # machine can exceed (a lost joint state, a descheduled runner); then the control
        # clock runs on and staleness is the right answer. Only in lockstep throughout is
        # no command stale, and (commands that arrived before activation are never
        # executed) only the first tick after START_REMOTE passive.
        if rig.lockstep.stats.timeouts == 0:
            assert remote.stale_events == 0
            assert passive in ([], [0]), passive
        else:
            assert len(passive) < len(commands) // 2, passive  # still mostly the runner's
    finally:
        runner.kill()  # SIGKILL: no goodbye
        runner.wait()
    # killed: the stale policy within the timeout plus one tick of control time
    clock = rig.loop.stack.clock
    last_arrival = rig.remote.buffer.read()[0]  # type: ignore[index]
    timeout = rig.remote.params.stale_command_timeout_ms / 1000.0
    period = rig.loop.period
    t_stale = None
    stale_before = rig.remote.stale_events
    for _ in range(round(5 * timeout / period)):
        t = clock.now()
        rig.loop.tick()
        if rig.remote.stale_events > stale_before:
            t_stale = t
            break
    assert t_stale is not None, "the robot never left the dead runner's commands"
    assert t_stale - last_arrival <= timeout + period + 1e-9
    cmd = rig.loop.stack.manager.table.commands
    assert not cmd[:, STIFFNESS].any()
    np.testing.assert_allclose(cmd[:, DAMPING], rig.remote.params.passive_damping)
    assert rig.loop.stack.mode_manager.state == "remote"  # stale is contained, not a fault
    # restarted: commands resume
    accepted = rig.remote.accepted
    runner = start_runner(rig.config)
    try:
        rig.runner_up(runner)
        rig.tick(1.0)
        assert rig.remote.accepted > accepted
        assert rig.loop.stack.manager.table.commands[:, STIFFNESS].any()
    finally:
        runner.send_signal(signal.SIGTERM)
        out, _ = runner.communicate(timeout=WAIT_S)
    assert runner.returncode == 0, out
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["published"] > 0 and summary["controller"] == CONTROLLER


def test_bar_mode_sends_intents_to_the_running_stack(rig: Rig) -> None:
    def bar_mode(*args: str) -> subprocess.CompletedProcess[str]:
        process = subprocess.Popen([*BAR, "mode", *args, "--config", str(rig.config)],
                                   cwd=ROOT, text=True, stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE)
        deadline = time.monotonic() + WAIT_S
        while process.poll() is None:  # the stack must tick to answer
            rig.tick(0.02)
            assert time.monotonic() < deadline
        out, err = process.communicate()
        return subprocess.CompletedProcess(process.args, process.returncode, out, err)

    done = bar_mode("damp")
    assert (done.returncode, done.stdout.strip()) == (0, "damp: zero_torque → damping"), done.stderr
    assert rig.loop.stack.mode_manager.state == "damping"
    refused = bar_mode("start_remote")
    assert refused.returncode == 1
    assert refused.stdout.strip().startswith("start_remote refused")
    assert "Traceback" not in refused.stderr


def test_bar_mode_without_a_stack_says_so(tmp_path: Path) -> None:
    config = robot_file(tmp_path, free_port())
    done = subprocess.run([*BAR, "mode", "damp", "--config", str(config)], cwd=ROOT,
                          capture_output=True, text=True, timeout=WAIT_S)
    assert done.returncode == 1
    assert "no running stack at tcp/127.0.0.1:" in done.stderr
    assert "Traceback" not in done.stderr


def test_a_runner_publishing_another_joint_order_is_rejected(rig: Rig, tmp_path: Path) -> None:
    text = rig.config.read_text()
    block = text[text.index("    remote_policy_controller:"):]
    joints_line = "        joints: *joints\n"
    assert joints_line in block
    swapped = block.replace(joints_line, "        joints: [left_hip_roll, left_hip_pitch, "
                            + ", ".join(_joints_after(rig, 2)) + "]\n", 1)
    other = tmp_path / "swapped.yaml"
    other.write_text(text.replace(block, swapped))
    runner = start_runner(other)
    try:
        rig.runner_up(runner)
        to_remote(rig)
        rig.tick(1.0)
    finally:
        runner.kill()
        runner.wait()
    remote = rig.remote
    assert remote.accepted == 0 and remote.rejected > 0
    assert remote.rejections["joint_names differ from the claimed order"] == remote.rejected
    cmd = rig.loop.stack.manager.table.commands
    assert not cmd[:, STIFFNESS].any()  # the passive stale policy: safe
    assert np.isfinite(cmd).all()


def _joints_after(rig: Rig, start: int) -> list[str]:
    return list(rig.loop.stack.manager.table.joint_names[start:])


def test_the_runner_process_leaves_out_the_checks_of_what_it_does_not_run(
    tmp_path: Path,
) -> None:
    from in_process import bar_main

    port = free_port()
    # The hardware model is missing: bar validate (and bar sim, bar run) refuse the file...
    no_model = robot_file(tmp_path, port, (("model: models/bar_lite.xml",
                                            "model: models/missing.xml"),), name="no_model.yaml")
    refused = bar_main("validate", no_model)
    assert refused.returncode == 1 and "missing.xml" in refused.stdout + refused.stderr
    # ...but the runner process runs no hardware, so it starts (and stops after 0 s).
    done = subprocess.run([*BAR, "policy", "run", str(no_model), "--connect",
                           f"tcp/127.0.0.1:{port}", "--duration", "0"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert json.loads(done.stdout.strip().splitlines()[-1])["policy"]
    # The runner's own policy is still checked: a missing one is refused, located.
    no_policy = robot_file(tmp_path, port, (("\n  policy: policies/demo_arm_swing.onnx",
                                             "\n  policy: policies/missing.onnx"),),
                           name="no_policy.yaml")
    refused = subprocess.run([*BAR, "policy", "run", str(no_policy), "--connect",
                              f"tcp/127.0.0.1:{port}", "--duration", "0"], cwd=ROOT,
                             capture_output=True, text=True, timeout=120)
    assert refused.returncode == 1
    assert "missing.onnx" in refused.stdout + refused.stderr
    assert "Traceback" not in refused.stdout + refused.stderr
