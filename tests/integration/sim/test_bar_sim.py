"""`bar sim` on bar_lite in MuJoCo: the operator's session, faults, recording, bad input."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
from in_process import bar_main
from sim_helpers import BAR, ROOT, bar_lite, run_bar, variant

from bar.record import TOPICS, read_recording
from bar.runtime.loop import ControlLoop
from bar.runtime.script import parse_script
from bar.runtime.session import run_session

STANDBY_POSE_TOLERANCE_RAD = 0.06
"""Arms hold the piano-ready pose against gravity with finite stiffness: the stated bound."""


def test_default_session_visits_the_states_in_order_and_reaches_the_standby_pose(
    tmp_path: Path,
) -> None:
    summary_path = tmp_path / "summary.json"
    result = run_bar("sim", str(bar_lite(tmp_path)), "--quiet", "--summary", str(summary_path))
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stdout + result.stderr
    summary = json.loads(summary_path.read_text())
    assert [t["to"] for t in summary["transitions"]] == [
        "damping", "standby", "remote", "damping", "standby", "locomotion", "damping", "finished"]
    assert [t["event"] for t in summary["transitions"]] == [
        "damp", "load", "start_remote", "damp", "load", "start_locomotion", "damp", "quit"]
    remote = summary["extra"]["remote_runner"]
    assert remote["mode"] == "process", remote["note"]  # a second process, over Zenoh
    assert remote["commands_accepted"] > 0 and remote["commands_rejected"] == 0
    assert remote["exit_code"] == 0 and remote["lockstep"]["waits"] > 0
    # In lockstep no command is ever stale: a late answer is asked for again (resend), and a
    # wait past --runner-timeout would have ended the run with an error, not a success.
    assert remote["stale_events"] == 0 and remote["lockstep"]["timeouts"] == 0, remote
    assert summary["final_state"] == "finished"
    assert summary["standby_pose_error_rad"] < STANDBY_POSE_TOLERANCE_RAD
    assert summary["update_rate"] == 500
    assert summary["real_time_factor"] > 0 and summary["wall_time_s"] > 0
    assert abs(summary["sim_time_s"] - 21.002) < 0.01
    assert not summary["safety_events"]
    assert "real-time factor" in result.stdout and "time in each mode" in result.stdout


def _faulted_session(sim_loop: ControlLoop, inject_at: float, inject) -> tuple[list, float]:  # type: ignore[no-untyped-def]
    injected: list[float] = []

    def hook(t: float) -> None:
        if t >= inject_at and not injected:
            inject(sim_loop)
            injected.append(t)

    sim_loop.after_write.append(hook)
    script = parse_script("1.0:damp,2.0:load,6.5:start_locomotion")
    summary = run_session(sim_loop, script, duration=8.0)
    return summary.transitions, injected[0]


def test_injected_tilt_in_the_policy_state_ends_in_damping_within_two_ticks(
    sim_loop: ControlLoop,
) -> None:
    transitions, t_fault = _faulted_session(
        sim_loop, 7.0, lambda loop: loop.stack.safety.inject("tilt"))
    fault = [t for t in transitions if t["event"] == "safety_fault"]
    assert len(fault) == 1 and fault[0]["from"] == "locomotion" and fault[0]["to"] == "damping"
    assert fault[0]["t"] - t_fault <= 2 * sim_loop.period + 1e-9
    assert sim_loop.stack.manager.active_controllers()[-1] == "damping_controller"


def test_a_joint_pushed_past_its_limit_in_the_simulator_ends_in_damping_within_two_ticks(
    sim_loop: ControlLoop,
) -> None:
    def push_elbow(loop: ControlLoop) -> None:
        hw = loop.stack.hardware
        joint = hw.model.joint("left_elbow")  # type: ignore[attr-defined]
        hw.data.qpos[joint.qposadr[0]] = 2.4 + 0.3  # type: ignore[attr-defined]

    transitions, t_fault = _faulted_session(sim_loop, 7.0, push_elbow)
    fault = [t for t in transitions if t["event"] == "safety_fault"]
    assert fault and fault[0]["from"] == "locomotion"
    assert "position_limit on left_elbow" in fault[0]["cause"]
    assert fault[0]["t"] - t_fault <= 2 * sim_loop.period + 1e-9


def test_the_recording_reads_back_with_every_topic_and_plots(tmp_path: Path) -> None:
    mcap, png = tmp_path / "run.mcap", tmp_path / "run.png"
    # Every recorded topic, standby finished and locomotion reached, in half the default
    # session (no remote runner: no topic of its is recorded).
    result = run_bar("sim", str(bar_lite(tmp_path)), "--quiet", "--record", str(mcap),
                     "--plot", str(png),
                     "--script", "1.0:damp,2.0:load,6.5:start_locomotion,9.5:damp,10.0:quit")
    assert result.returncode == 0, result.stderr
    data = read_recording(mcap)
    assert set(TOPICS) <= set(data), set(TOPICS) - set(data)
    # /control_mode is a ROS 2 String of the mode's JSON ("mode"); bar's JSON says "state".
    states = [m.get("mode", m.get("state")) for _, m in data["/control_mode"]]
    assert states[0] == "zero_torque" and "locomotion" in states
    js = data["/lite/joint_states"]
    assert len(js[0][1]["position"]) == 23 and js[-1][0] > 9.0
    assert data["/standby_controller/state"][-1][1]["is_finished"] is True
    assert png.stat().st_size > 10_000
    plotted = bar_main("plot", str(mcap), "-o", str(tmp_path / "again.png"))
    assert plotted.returncode == 0 and (tmp_path / "again.png").exists()


def test_ctrl_c_still_closes_the_recording(tmp_path: Path) -> None:
    mcap = tmp_path / "interrupted.mcap"
    proc = subprocess.Popen([*BAR, "sim", str(bar_lite(tmp_path)), "--realtime", "--quiet",
                             "--record", str(mcap), "--duration", "60"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not mcap.exists() or mcap.stat().st_size < 2000:
        assert time.monotonic() < deadline, "the run never started recording"
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in out
    assert "Traceback" not in out + err
    data = read_recording(mcap)
    assert data["/lite/joint_states"], "the recording holds what was run"


def test_an_unstable_simulation_is_a_safety_fault_and_ends_the_run(sim_loop: ControlLoop) -> None:
    def blow_up(t: float) -> None:
        if t >= 1.5:
            sim_loop.stack.hardware.data.qvel[5] = np.nan  # type: ignore[attr-defined]

    sim_loop.after_write.append(blow_up)
    hw = sim_loop.stack.hardware
    summary = run_session(sim_loop, parse_script("1.0:damp,2.0:load"), duration=5.0,
                          stop_check=lambda: hw.diverged)  # type: ignore[attr-defined]
    assert "unstable" in summary.error
    assert summary.sim_time_s < 1.6
    assert sim_loop.stack.safety.status.ok is False


def test_a_model_that_does_not_compile_is_a_clear_error(tmp_path: Path) -> None:
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody><body><joint name='a'/></body></worldbody>")
    robot = variant(tmp_path, "model: models/bar_lite.xml", f"model: {broken}")
    for command in (["validate", str(robot)], ["sim", str(robot), "--quiet"]):
        result = bar_main(*command)
        assert result.returncode == 1
        assert "cannot be read" in result.stdout + result.stderr
        assert "Traceback" not in result.stdout + result.stderr


def test_a_joint_missing_from_the_model_is_named(tmp_path: Path) -> None:
    robot = variant(tmp_path, "{name: waist_yaw,", "{name: waist_pitch,")
    robot.write_text(robot.read_text().replace("waist_yaw,\n", "waist_pitch,\n"))
    result = bar_main("validate", str(robot))
    assert result.returncode == 1
    assert "['waist_pitch']" in result.stdout
    assert "joints of the model not in the robot: ['waist_yaw']" in result.stdout


def test_a_control_period_that_is_not_whole_physics_steps_is_refused(tmp_path: Path) -> None:
    robot = variant(tmp_path, "update_rate: 500", "update_rate: 300")
    result = bar_main("validate", str(robot))
    assert result.returncode == 1
    assert "hardware.timestep" in result.stdout
    assert "not a whole number of physics steps" in result.stdout


def test_the_free_floating_variant_runs_held_by_its_support(tmp_path: Path) -> None:
    robot = variant(tmp_path, "base: fixed ", "base: floating ")
    summary_path = tmp_path / "s.json"
    result = bar_main("sim", str(robot), "--quiet", "--duration", "3", "--summary",
                     str(summary_path))
    assert result.returncode == 0, result.stderr
    summary = json.loads(summary_path.read_text())
    assert summary["sim_time_s"] > 2.9
    assert summary["base"]["fell"] is False and summary["base"]["support"] == "weld"


def test_viewer_without_a_display_says_so_plainly() -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    result = subprocess.run([*BAR, "sim", "--viewer", "--quiet"], cwd=ROOT, env=env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 1
    assert "--viewer needs a display" in result.stderr
    assert "Traceback" not in result.stderr


def test_a_bad_script_is_a_clear_error() -> None:
    result = bar_main("sim", "--script", "1.0:dmap", "--quiet")
    assert result.returncode == 1
    assert "unknown action 'dmap'" in result.stderr
    assert "Traceback" not in result.stderr


def test_outputs_go_into_folders_that_do_not_exist_yet(tmp_path: Path) -> None:
    out = tmp_path / "new" / "folder"
    result = bar_main("sim", str(bar_lite(tmp_path)), "--quiet", "--duration", "1",
                     "--record", str(out / "r.mcap"),
                     "--summary", str(out / "s.json"), "--plot", str(out / "p.png"))
    assert result.returncode == 0, result.stderr
    assert all((out / name).exists() for name in ("r.mcap", "s.json", "p.png"))


def test_an_output_that_cannot_be_written_is_a_clear_usage_error_before_the_run() -> None:
    result = bar_main("sim", "--quiet", "--duration", "1", "--record", "/proc/bar/r.mcap")
    assert result.returncode == 2
    assert "transitions:" not in result.stdout
    assert "cannot write the recording /proc/bar/r.mcap" in result.stderr
    assert "Traceback" not in result.stderr


def test_a_duration_that_is_not_positive_is_a_usage_error() -> None:
    for value in ("-1", "0", "nan", "soon"):
        result = bar_main("sim", "--duration", value, "--quiet")
        assert result.returncode == 2, value
        assert "--duration" in result.stderr and "Traceback" not in result.stderr
