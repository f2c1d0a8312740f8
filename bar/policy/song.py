"""Piano songs: a MIDI file as "which keys must be down when", and key-press tracking.

:class:`MidiSong` reads every track of a MIDI file with mido (tempo changes included, so
times are seconds) and keeps each note as an interval [on, off) — a note-on with velocity
0 counts as a note-off, a note still on at the end lasts to the end of the file. Key ``k``
is MIDI note ``first_note + k``; notes outside the keyboard are counted and ignored.
``goal_at(t)`` is 1 for every key whose note sounds at song time ``t - lead_in_s``.
Files bar cannot time are refused plainly: type 2, SMPTE time division, 0 ticks per beat,
and anything that is not a regular file (a FIFO is not opened).

:class:`KeyPressTracker` compares, at each policy step, the keys that must be down now
(the goal at lookahead 0) with the keys that *are* down, and sums true positives (down
and wanted), false positives (down, not wanted) and false negatives (wanted, not down)
over the steps: precision = TP/(TP+FP), recall = TP/(TP+FN), F1 = 2TP/(2TP+FP+FN). Which
keys are down comes from the robot's state; see :class:`~bar.policy.piano.PianoPolicyRunner`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bar.files import regular_file_problem
from bar.policy.errors import PolicyError


class MidiSong:
    """The note intervals of a MIDI file, queried by time."""

    def __init__(self, path: str | Path, first_note: int = 21, keys: int = 88,
                 lead_in_s: float = 0.0) -> None:
        import mido

        self.path = Path(path)
        self.first_note = first_note
        self.keys = keys
        self.lead_in_s = lead_in_s
        if not self.path.exists():
            raise PolicyError(f"MIDI file {self.path} does not exist")
        unreadable = regular_file_problem(self.path)  # a FIFO would block mido's open
        if unreadable:
            raise PolicyError(f"cannot read the MIDI file {self.path}: {unreadable}")
        try:
            midi = mido.MidiFile(str(self.path))
        except Exception as exc:  # mido raises OSError, EOFError, ValueError, KeyError...
            raise PolicyError(f"{self.path} is not a readable MIDI file: {exc}") from None
        if midi.type == 2:
            raise PolicyError(f"{self.path} is a type-2 MIDI file (independent sequences); "
                              "bar plays type 0 and type 1 files")
        if midi.ticks_per_beat < 0 or midi.ticks_per_beat >= 0x8000:  # top bit: SMPTE
            raise PolicyError(f"{self.path} uses SMPTE time division; bar reads files timed "
                              "in ticks per beat")
        if midi.ticks_per_beat <= 0:
            raise PolicyError(f"{self.path}: ticks_per_beat is {midi.ticks_per_beat}; a MIDI "
                              "file needs at least 1 tick per beat")
        try:
            events = list(midi)  # merged tracks; msg.time is seconds since the previous one
        except Exception as exc:  # a tempo of 0, a track mido cannot merge...
            raise PolicyError(f"{self.path}: the MIDI events cannot be timed: {exc}") from None
        starts: list[float] = []
        ends: list[float] = []
        notes: list[int] = []
        sounding: dict[tuple[int, int], list[float]] = {}
        self.ignored_notes = 0
        t = 0.0
        for msg in events:
            t += float(msg.time)
            if msg.type not in ("note_on", "note_off"):
                continue
            key = (getattr(msg, "channel", 0), msg.note)
            if msg.type == "note_on" and msg.velocity > 0:
                sounding.setdefault(key, []).append(t)
                continue
            if sounding.get(key):
                start = sounding[key].pop(0)
                self._add(starts, ends, notes, start, t, msg.note)
        for (_, note), pending in sounding.items():
            for start in pending:
                self._add(starts, ends, notes, start, t, note)
        self.duration = t
        self.starts = np.asarray(starts, dtype=float)
        self.ends = np.asarray(ends, dtype=float)
        self.key_index = np.asarray(notes, dtype=np.intp) - first_note

    def _add(self, starts: list[float], ends: list[float], notes: list[int], start: float,
             end: float, note: int) -> None:
        if not self.first_note <= note < self.first_note + self.keys:
            self.ignored_notes += 1
            return
        if end > start:
            starts.append(start)
            ends.append(end)
            notes.append(note)

    @property
    def note_count(self) -> int:
        """Notes on the keyboard."""
        return len(self.starts)

    def goal_at(self, time: float, out: NDArray[Any]) -> None:
        """1 for each key that must be down at episode time ``time``, else 0."""
        out[:] = 0.0
        t = time - self.lead_in_s
        active = (self.starts <= t) & (t < self.ends)
        out[self.key_index[active]] = 1.0

    def goal(self, time: float) -> NDArray[np.bool_]:
        """:meth:`goal_at` as booleans (a new array)."""
        out = np.zeros(self.keys)
        self.goal_at(time, out)
        return out > 0.5


@dataclass
class KeyPressTracker:
    """Sums of key-press agreement over policy steps."""

    true_positives: int = 0
    false_positives: int = 0
    false_negatives: int = 0
    steps: int = 0

    def update(self, goal: NDArray[np.bool_], pressed: NDArray[np.bool_]) -> None:
        """Count one step: ``goal`` keys that must be down, ``pressed`` keys that are."""
        self.true_positives += int(np.count_nonzero(goal & pressed))
        self.false_positives += int(np.count_nonzero(pressed & ~goal))
        self.false_negatives += int(np.count_nonzero(goal & ~pressed))
        self.steps += 1

    @property
    def precision(self) -> float | None:
        """TP / (TP + FP); None when no key was ever pressed."""
        down = self.true_positives + self.false_positives
        return self.true_positives / down if down else None

    @property
    def recall(self) -> float | None:
        """TP / (TP + FN); None when no key ever had to be pressed."""
        wanted = self.true_positives + self.false_negatives
        return self.true_positives / wanted if wanted else None

    @property
    def f1(self) -> float | None:
        """2TP / (2TP + FP + FN); None when nothing was pressed nor wanted."""
        denominator = 2 * self.true_positives + self.false_positives + self.false_negatives
        return 2 * self.true_positives / denominator if denominator else None

    def as_dict(self) -> dict[str, Any]:
        """Counts and scores, JSON-ready."""
        return {"steps": self.steps, "true_positives": self.true_positives,
                "false_positives": self.false_positives,
                "false_negatives": self.false_negatives, "precision": self.precision,
                "recall": self.recall, "f1": self.f1}
