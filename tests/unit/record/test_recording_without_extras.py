"""`bar sim --record` without the ros2 and live extras: bar's JSON channels, and a plain note."""

from __future__ import annotations

import contextlib
import io
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader

from bar.cli.main import main
from bar.record import plot_recording, read_recording

ROOT = Path(__file__).resolve().parents[3]


def test_without_mcap_ros2_or_foxglove_the_file_has_the_json_channels_and_bar_says_why(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    # None in sys.modules is how Python spells "not installed": the import raises.
    for name in ("mcap_ros2", "mcap_ros2._dynamic", "mcap_ros2.decoder", "foxglove",
                 "foxglove.messages"):
        monkeypatch.setitem(sys.modules, name, None)
    out, err = io.StringIO(), io.StringIO()
    path = tmp_path / "run.mcap"
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["sim", str(ROOT / "configs/bar_lite.yaml"), "--duration", "0.5",
                     "--quiet", "--script", "0.2:damp", "--record", str(path)])
    assert code == 0, err.getvalue()
    said = err.getvalue()
    assert "ROS 2 typed channels" in said and "pip install 'bar[ros2]'" in said
    assert "pip install 'bar[live]'" in said and "/robot_scene" in said
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    channels = {c.topic: (c.message_encoding, summary.schemas[c.schema_id].name)
                for c in summary.channels.values()}
    assert channels["/lite/joint_states"] == ("json", "bar_msgs/JointState")
    assert channels["/control_mode"] == ("json", "bar_msgs/ControlMode")
    assert not {"/tf", "/tf_static", "/robot_scene"} & set(channels)
    rows = read_recording(path)  # still on the epoch, read back as stack time
    assert 0.0 <= rows["/lite/joint_states"][0][0] < 0.01
    assert plot_recording(path, tmp_path / "run.png").stat().st_size > 10_000
