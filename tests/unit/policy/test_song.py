"""MIDI songs (mido files built here), the song_goal term, and key-press scores."""

from __future__ import annotations

from pathlib import Path

import mido
import numpy as np
import pytest

from bar.policy.errors import PolicyError
from bar.policy.metadata import ObservationTermSpec
from bar.policy.observation import ObservationPacker
from bar.policy.song import KeyPressTracker, MidiSong
from bar.policy.terms import Frame, TermContext

C4, E4 = 60, 64


def midi_file(path: Path, tempo_us: int = 500_000) -> Path:
    """C4 for one beat, then C4+E4 for one beat, at ``tempo_us`` per beat (480 ticks)."""
    mid = mido.MidiFile(ticks_per_beat=480)
    track = mido.MidiTrack()
    mid.tracks.append(track)
    track.append(mido.MetaMessage("set_tempo", tempo=tempo_us, time=0))
    track.append(mido.Message("note_on", note=C4, velocity=64, time=0))
    track.append(mido.Message("note_off", note=C4, velocity=0, time=480))
    track.append(mido.Message("note_on", note=C4, velocity=64, time=0))
    track.append(mido.Message("note_on", note=E4, velocity=64, time=0))
    track.append(mido.Message("note_on", note=C4, velocity=0, time=480))  # velocity 0 = off
    track.append(mido.Message("note_off", note=E4, velocity=0, time=0))
    track.append(mido.Message("note_on", note=10, velocity=64, time=0))  # below the keyboard
    track.append(mido.Message("note_off", note=10, velocity=0, time=10))
    mid.save(str(path))
    return path


def test_notes_become_key_intervals_in_seconds(tmp_path: Path) -> None:
    song = MidiSong(midi_file(tmp_path / "s.mid"))  # 0.5 s per beat
    assert song.note_count == 3 and song.ignored_notes == 1
    assert np.flatnonzero(song.goal(0.25)).tolist() == [C4 - 21]
    assert np.flatnonzero(song.goal(0.75)).tolist() == [C4 - 21, E4 - 21]
    assert not song.goal(1.2).any()


def test_tempo_changes_the_times(tmp_path: Path) -> None:
    song = MidiSong(midi_file(tmp_path / "s.mid", tempo_us=1_000_000))  # 1 s per beat
    assert song.goal(0.75).sum() == 1 and song.goal(1.5).sum() == 2


def test_lead_in_delays_the_song(tmp_path: Path) -> None:
    song = MidiSong(midi_file(tmp_path / "s.mid"), lead_in_s=1.0)
    assert not song.goal(0.25).any() and song.goal(1.25).sum() == 1


def test_song_goal_term_stacks_the_lookahead(tmp_path: Path) -> None:
    song = MidiSong(midi_file(tmp_path / "s.mid"), first_note=C4, keys=8)
    context = TermContext(("j",), np.zeros(1), 0.25, {"song": song})
    spec = ObservationTermSpec(name="song_goal", params={"lookahead": 2})
    packer = ObservationPacker([spec], context)
    f = Frame.zeros(1)
    f.time = 0.25
    out = packer.pack(f)[0].reshape(3, 8)
    assert out[0].tolist() == [1, 0, 0, 0, 0, 0, 0, 0]  # t = 0.25: C4
    assert out[1].tolist() == [1, 0, 0, 0, 1, 0, 0, 0]  # t = 0.5: C4 + E4
    assert out[2].tolist() == [1, 0, 0, 0, 1, 0, 0, 0]  # t = 0.75


def test_a_term_keyboard_that_differs_from_the_song_is_refused(tmp_path: Path) -> None:
    song = MidiSong(midi_file(tmp_path / "s.mid"))
    context = TermContext(("j",), np.zeros(1), 0.02, {"song": song})
    with pytest.raises(PolicyError, match=r"covers notes 24\.\.111; the song provider covers "
                                          r"21\.\.108"):
        ObservationPacker([ObservationTermSpec(name="song_goal", params={"first_note": 24})],
                          context)


def test_not_a_midi_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.mid"
    bad.write_bytes(b"not midi")
    with pytest.raises(PolicyError, match="is not a readable MIDI file"):
        MidiSong(bad)


def test_precision_recall_f1() -> None:
    t = KeyPressTracker()
    assert (t.precision, t.recall, t.f1) == (None, None, None)
    goal = np.array([True, True, False, False])
    t.update(goal, np.array([True, False, True, False]))  # TP 1, FP 1, FN 1
    t.update(goal, np.array([True, True, False, False]))  # TP 2
    assert (t.true_positives, t.false_positives, t.false_negatives) == (3, 1, 1)
    assert t.precision == pytest.approx(0.75) and t.recall == pytest.approx(0.75)
    assert t.f1 == pytest.approx(0.75)
