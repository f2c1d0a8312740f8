"""bar sim plays the song on bar_lite in the remote tier and scores it (issue 15)."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
PIANO = ROOT / "configs" / "bar_lite_piano.yaml"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _robot_file(tmp_path: Path, policy: str = "piano_player.onnx") -> Path:
    text = PIANO.read_text()
    for rel in ("models/", "policies/", "songs/"):
        text = text.replace(f": {rel}", f": {ROOT}/configs/{rel}")
    text = text.replace(f"{ROOT}/configs/policies/piano_player.onnx",
                        f"{ROOT}/configs/policies/{policy}")
    text = text.replace("tcp/127.0.0.1:7448", f"tcp/127.0.0.1:{_free_port()}")
    text = text.replace("hardware:", f"mode_manager:\n  statechart: {ROOT}/statecharts/"
                        "mode_manager.yaml\n\nhardware:", 1)
    path = tmp_path / "piano.yaml"
    path.write_text(text)
    return path


def _sim(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "bar.cli.main", "sim", *args, "--quiet"],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_bar_sim_plays_the_song_with_f1_above_0_9_with_the_runner_in_a_second_process(
        tmp_path: Path) -> None:
    summary, record, roll = tmp_path / "s.json", tmp_path / "run.mcap", tmp_path / "roll.png"
    result = _sim(str(_robot_file(tmp_path)), "--summary", str(summary), "--record", str(record))
    assert result.returncode == 0, result.stdout + result.stderr
    s = json.loads(summary.read_text())
    assert s["extra"]["remote_runner"]["mode"] == "process"
    events = [t["event"] for t in s["transitions"]]
    assert events == ["damp", "load", "start_remote", "damp", "quit"]
    piano = s["piano"]
    assert piano["notes_in_song"] >= 16
    assert piano["f1"] >= 0.9, piano
    assert piano["precision"] >= 0.85 and piano["recall"] >= 0.85
    notes = {p["note"] for p in piano["presses"]}
    assert any(n < 60 for n in notes) and any(n >= 60 for n in notes)  # both hands played
    assert all(p["off"] is None or p["off"] > p["on"] for p in piano["presses"])
    plotted = subprocess.run([sys.executable, "-m", "bar.cli.main", "plot", str(record), "-o",
                              str(roll), "--piano"], cwd=ROOT, capture_output=True, text=True,
                             timeout=120)
    assert plotted.returncode == 0, plotted.stderr
    assert roll.stat().st_size > 10_000


def test_the_demo_arm_swing_instead_of_the_player_scores_near_zero(tmp_path: Path) -> None:
    summary = tmp_path / "s.json"
    result = _sim(str(_robot_file(tmp_path, "demo_arm_swing.onnx")), "--summary",
                  str(summary), "--runner", "inprocess")
    assert result.returncode == 0, result.stdout + result.stderr
    piano = json.loads(summary.read_text())["piano"]
    assert piano["steps"] > 400  # it was scored over the whole song
    assert (piano["f1"] or 0.0) < 0.1, piano
