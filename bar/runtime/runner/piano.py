"""``bar/PianoPolicyRunner``: the policy runner for the piano task.

It needs a song (``policy_runner.inputs.song.midi``): the song_goal observation term reads
it, and the runner scores how well the robot plays it. **Which keys are down** comes from
the robot's state on ``piano.key_state_topic`` (default ``/piano/key_states``): a
JointState whose names are ``<key_name_prefix><MIDI note>`` (``key_60`` is middle C) and
whose positions are the keys' depressions — a key is pressed when its position is at least
``press_threshold``. A simulated piano publishes its key joints there; a real one through
whatever reads its key sensors (a MIDI input, say). Keys not in the message count as up.

At every published step the runner compares the goal at that instant (lookahead 0) with
the newest key state and accumulates precision, recall and F1
(:class:`~bar.policy.song.KeyPressTracker`); they are logged every ``report_every_s`` and
are part of the runner's summary. Until a key state arrives the scores say so rather than
counting the keyboard as silent.
"""

from __future__ import annotations

import logging
import math
import threading
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bar.msgs import JointState
from bar.policy.errors import PolicyError
from bar.policy.runner_spec import PolicyRunnerSpec
from bar.policy.runner_target import RunnerTarget
from bar.policy.song import KeyPressTracker, MidiSong
from bar.runtime.runner.policy import PolicyRunner
from bar.topics import PIANO_KEY_STATES
from bar.transport import Bus

log = logging.getLogger(__name__)


class PianoPolicyRunner(PolicyRunner):
    """A PolicyRunner with a song goal and key-press tracking."""

    @classmethod
    def spec_problems(cls, spec: PolicyRunnerSpec) -> list[tuple[str, str]]:
        """A song is required."""
        if spec.inputs.song is None:
            return [("inputs", "bar/PianoPolicyRunner needs inputs.song.midi")]
        return []

    def __init__(self, target: RunnerTarget, spec: PolicyRunnerSpec, policy: Path,
                 bus: Bus) -> None:
        if spec.inputs.song is None:
            raise PolicyError("bar/PianoPolicyRunner needs a song: set "
                              "policy_runner.inputs.song.midi to a MIDI file")
        super().__init__(target, spec, policy, bus)
        song = self.providers["song"]
        assert isinstance(song, MidiSong)
        self.song = song
        self.tracker = KeyPressTracker()
        self._pressed: NDArray[np.bool_] | None = None
        self._key_lock = threading.Lock()
        self._goal = np.zeros(song.keys)
        self._last_score_report = -math.inf
        piano = spec.piano
        self._subs.append(bus.subscribe(piano.key_state_topic, self.on_key_state,
                                        PIANO_KEY_STATES.qos))

    def topics_in(self) -> list[str]:
        return [*super().topics_in(), self.spec.piano.key_state_topic]

    def on_key_state(self, msg: JointState) -> None:
        """Which keys are down, from the key joints' positions."""
        piano = self.spec.piano
        song = self.song
        pressed = np.zeros(song.keys, dtype=bool)
        positions = np.asarray(msg.position, dtype=float)
        for name, value in zip(msg.name, positions, strict=False):
            if not name.startswith(piano.key_name_prefix):
                continue
            try:
                key = int(name[len(piano.key_name_prefix):]) - song.first_note
            except ValueError:
                continue
            if 0 <= key < song.keys and value >= piano.press_threshold:
                pressed[key] = True
        with self._key_lock:
            self._pressed = pressed

    def on_episode_start(self, stamp: float) -> None:
        self.tracker = KeyPressTracker()

    def after_step(self, stamp: float, episode_time: float) -> None:
        with self._key_lock:
            pressed = self._pressed
        if pressed is None:
            return
        self.song.goal_at(episode_time, self._goal)
        self.tracker.update(self._goal > 0.5, pressed)
        if episode_time - self._last_score_report >= self.spec.piano.report_every_s or \
                episode_time < self._last_score_report:
            self._last_score_report = episode_time
            log.info("piano: %s", self.scores_line())

    def scores_line(self) -> str:
        """``precision 0.91, recall 0.85, F1 0.88 over 250 steps``."""
        if self._pressed is None:
            return (f"no key state received on {self.spec.piano.key_state_topic}: key-press "
                    "tracking unavailable")
        t = self.tracker

        def fmt(v: float | None) -> str:
            return "n/a" if v is None else f"{v:.3f}"

        return (f"precision {fmt(t.precision)}, recall {fmt(t.recall)}, F1 {fmt(t.f1)} over "
                f"{t.steps} steps")

    def summary(self) -> dict[str, Any]:
        out = super().summary()
        out["song"] = {"midi": str(self.song.path), "notes": self.song.note_count,
                       "duration_s": round(self.song.duration, 3)}
        out["key_press"] = self.tracker.as_dict() if self._pressed is not None else None
        return out
