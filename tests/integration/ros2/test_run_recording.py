"""`bar run --record`: the same ROS 2 typed recording on the wall clock (simulated motors on
virtual CAN buses), written by its own process, which never outlives the run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("mcap_ros2", reason="needs the ros2 extra: pip install 'bar[ros2]'")

from integration.stop_helpers import children, gone, kill_if_alive, read_until, spawn, wait_for
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from bar.config import load_config
from bar.record import read_recording

ROOT = Path(__file__).resolve().parents[3]
CONFIG = ROOT / "configs/bar_lite_can.yaml"


def test_bar_run_records_joint_states_in_ros2_types_on_the_wall_clock(tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    before = time.time_ns()
    ran = subprocess.run([sys.executable, "-m", "bar.cli.main", "run", str(CONFIG),
                          "--duration", "1", "--no-realtime", "--no-transport", "--script",
                          "0.3:damp", "--record", str(path)],
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert ran.returncode == 0, ran.stdout + ran.stderr
    assert f"recording: {path}" in ran.stdout + ran.stderr
    decode = DecoderFactory()
    states, modes = [], []
    with path.open("rb") as stream:
        reader = make_reader(stream)
        epoch = int(next(m for m in reader.iter_metadata()
                         if m.name == "bar.time").metadata["epoch_ns"])
        for schema, channel, message in reader.iter_messages(
                topics=["/lite/joint_states", "/control_mode"]):
            decoded = decode.decoder_for(channel.message_encoding, schema)(message.data)
            (states if channel.topic == "/lite/joint_states" else modes).append(
                (decoded, message.log_time))
    joints = list(load_config(CONFIG).robot.joint_names)
    assert states and all(list(s.name) == joints for s, _ in states)
    assert before <= states[0][1] <= time.time_ns()  # log times on the wall clock's epoch
    assert 0 <= states[0][1] - epoch < 60 * 10**9  # and stack time from the metadata
    assert any('"mode":"damping"' in m.data for m, _ in modes)


def _writer_of(pid: int) -> int | None:
    """The recording's writer process started by ``pid``, if it runs."""
    for child in children(pid):
        try:
            if b"bar.record._writer_main" in Path(f"/proc/{child}/cmdline").read_bytes():
                return child
        except OSError:
            continue
    return None


def _run(path: Path, duration: str) -> subprocess.Popen[str]:
    return spawn("run", str(CONFIG), "--duration", duration, "--no-realtime",
                 "--no-transport", "--script", "0.3:damp", "--record", str(path))


@pytest.mark.parametrize("sig", [None, signal.SIGTERM])
def test_the_writer_process_is_gone_when_bar_run_ends_or_is_terminated(
        tmp_path: Path, sig: int | None) -> None:
    path = tmp_path / "run.mcap"
    proc = _run(path, "60" if sig else "2")
    writer = None
    try:
        writer = wait_for("the writer process", lambda: _writer_of(proc.pid))
        assert isinstance(writer, int)
        if sig is not None:
            assert proc.stdout is not None
            read_until(proc.stdout, "→ damping")  # the loop has run a while
            proc.send_signal(sig)
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == (143 if sig else 0), out + err
        assert "Traceback" not in err, err
        wait_for("the writer to end with bar run", lambda: gone(writer), timeout=30)
        with path.open("rb") as stream:  # finished whole (summary and index), even on SIGTERM
            assert make_reader(stream).get_summary() is not None
        assert read_recording(path)["/lite/joint_states"]
        assert f"recording: {path}" in out + err
    finally:
        kill_if_alive(proc.pid)
        kill_if_alive(writer if isinstance(writer, int) else None)


def test_a_killed_writer_is_reported_and_bar_run_still_finishes_with_its_summary(
        tmp_path: Path) -> None:
    path = tmp_path / "run.mcap"
    proc = _run(path, "3")
    writer = None
    try:
        assert proc.stdout is not None
        seen = read_until(proc.stdout, "start in zero_torque")
        writer = wait_for("the writer process", lambda: _writer_of(proc.pid))
        assert isinstance(writer, int)
        os.kill(writer, signal.SIGKILL)
        out, err = proc.communicate(timeout=120)
    finally:
        kill_if_alive(proc.pid)
    out = seen + out
    assert proc.returncode == 1, out + err  # a failed output, as a full disk is
    assert (f"bar run: error: cannot write the recording {path}: its writer process was "
            "killed by SIGKILL") in out + err
    assert "ended:" in out and "Traceback" not in err  # the run and its report went on
