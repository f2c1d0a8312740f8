"""`bar run --record`: the same ROS 2 typed recording on the wall clock (simulated motors on
virtual CAN buses), written by its own thread."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("mcap_ros2", reason="needs the ros2 extra: pip install 'bar[ros2]'")

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from bar.config import load_config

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
