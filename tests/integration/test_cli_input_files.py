"""Input files bar cannot use are clear errors: MIDI it cannot time, corrupted ONNX, FIFOs."""

from __future__ import annotations

import os
import struct
import subprocess
from pathlib import Path

import mido
import pytest
from stop_helpers import BAR, ENV, ROOT

from bar.policy.errors import PolicyError
from bar.policy.onnx_model import OnnxPolicyModel, graph_signature
from bar.policy.song import MidiSong

POLICY = ROOT / "configs" / "policies" / "demo_arm_swing.onnx"


def _midi(division: int, kind: int = 0) -> bytes:
    track = b"\x00\x90\x3c\x40\x60\x80\x3c\x00\x00\xff\x2f\x00"  # one note, end of track
    return (b"MThd" + struct.pack(">IHHH", 6, kind, 1, division)
            + b"MTrk" + struct.pack(">I", len(track)) + track)


@pytest.mark.parametrize(("data", "message"), [
    (_midi(0), "ticks_per_beat is 0; a MIDI file needs at least 1 tick per beat"),
    (_midi(0xE728), "uses SMPTE time division; bar reads files timed in ticks per beat"),
    (_midi(480, kind=2), "is a type-2 MIDI file (independent sequences)"),
])
def test_midi_files_bar_cannot_time_are_clear_errors(tmp_path: Path, data: bytes,
                                                    message: str) -> None:
    path = tmp_path / "song.mid"
    path.write_bytes(data)
    with pytest.raises(PolicyError, match="^" + str(path)) as err:
        MidiSong(path)
    assert message in str(err.value)


def test_a_good_midi_file_still_reads(tmp_path: Path) -> None:
    path = tmp_path / "song.mid"
    path.write_bytes(_midi(480))
    song = MidiSong(path)
    assert song.note_count == 1 and song.duration > 0
    assert mido.MidiFile(str(path)).ticks_per_beat == 480


def test_a_fifo_is_refused_as_midi_or_onnx_without_blocking(tmp_path: Path) -> None:
    fifo = tmp_path / "input"
    os.mkfifo(fifo)  # nobody writes: an open for reading would block forever
    with pytest.raises(PolicyError, match="a FIFO \\(named pipe\\), not a regular file"):
        MidiSong(fifo)
    with pytest.raises(PolicyError, match="a FIFO \\(named pipe\\), not a regular file"):
        OnnxPolicyModel(fifo)
    with pytest.raises(PolicyError, match="a FIFO \\(named pipe\\), not a regular file"):
        graph_signature(fifo)


def test_a_corrupted_onnx_is_a_clear_error_in_the_library_and_the_cli(tmp_path: Path) -> None:
    broken = tmp_path / "broken.onnx"
    broken.write_bytes(POLICY.read_bytes()[:300])
    with pytest.raises(PolicyError, match="not a readable ONNX model"):
        graph_signature(broken)
    with pytest.raises(PolicyError, match="onnxruntime cannot load"):
        OnnxPolicyModel(broken)
    r = subprocess.run([*BAR, "policy", "inspect", str(broken)], cwd=ROOT, env=ENV,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 1
    assert "not a readable ONNX" in r.stderr and "Traceback" not in r.stderr


def test_bar_sim_on_a_fifo_is_refused_at_once(tmp_path: Path) -> None:
    fifo = tmp_path / "robot.yaml"
    os.mkfifo(fifo)
    r = subprocess.run([*BAR, "sim", str(fifo)], cwd=ROOT, env=ENV, capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 1
    assert f"cannot read {fifo}: a FIFO (named pipe), not a regular file" in r.stderr
