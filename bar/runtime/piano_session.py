"""The piano task on the stack's side: publish the key states, score the song, say how long.

When the hardware is a MuJoCo scene with a keyboard (:class:`~bar.hardware.piano_sensor.
KeyboardSensor`), :class:`PianoSession` is a tick hook (before the controllers, so a key
state goes out before the joint state of the same tick) that

* publishes the keys' depressions as a JointState on ``policy_runner.piano.key_state_topic``
  at the runner's rate — on the ticks where the runner steps (the policy's ``policy_dt``
  grid, :func:`bar.policy.checks.policy_step`), so that the runner's newest key state is
  always the one of the state it acts on;
* scores the key presses as the PianoPolicyRunner does, from the first command of the
  runner's episode (its stamp is the episode start) for as long as the runner's controller
  is active: at each policy step the song's goal against the keys at least
  ``press_threshold`` down (true/false positives, false negatives → precision, recall, F1),
  and every key press as note on/off times (episode seconds); the goal is published on
  :data:`GOAL_TOPIC` so a recording can draw goal against played.

The score is the stack's own, so the summary has it whatever process the runner lives in.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bar.hardware.piano_sensor import KeyboardSensor, sensor_of
from bar.msgs import Header, JointState, MITCommand
from bar.policy.checks import policy_step
from bar.policy.runner_spec import PolicyRunnerSpec
from bar.policy.song import KeyPressTracker, MidiSong
from bar.runtime.loop import ControlLoop
from bar.topics import PIANO_GOAL
from bar.transport import reliable

GOAL_TOPIC = PIANO_GOAL.name
"""JointState of the keys the song wants down (1) at each scored step."""
PIANO_RUNNER = "bar/PianoPolicyRunner"
SCRIPT_START_REMOTE_S = 6.5


def _policy_dt(loaded: Any, spec: PolicyRunnerSpec, fallback: float) -> float:
    from bar.config.policy_runner import resolve_policy
    from bar.errors import BarError
    from bar.policy.engine import load_metadata

    try:
        meta = load_metadata(resolve_policy(loaded, spec, None)).metadata
    except BarError:
        return fallback
    return meta.policy_dt if meta is not None else fallback


def _song(loaded: Any, spec: PolicyRunnerSpec) -> MidiSong | None:
    song = spec.inputs.song
    if song is None:
        return None
    return MidiSong(Path(loaded.path).parent / song.midi, song.first_note, song.keys,
                    song.lead_in_s)


def piano_script(loaded: Any) -> str | None:
    """``bar sim``'s default script for a piano runner: damp, load, start_remote, the song, damp.

    None when the robot file's runner is not a piano runner with a song.
    """
    spec = loaded.config.policy_runner
    if spec is None or spec.type != PIANO_RUNNER or not spec.policy:
        return None
    song = _song(loaded, spec)
    if song is None:
        return None
    end = SCRIPT_START_REMOTE_S + song.lead_in_s + song.duration + 1.0
    return (f"1.0:damp,2.0:load,{SCRIPT_START_REMOTE_S}:start_remote,{end:.2f}:damp,"
            f"{end + 1.0:.2f}:quit")


class PianoSession:
    """Key states out, key presses scored; see the module docstring."""

    def __init__(self, loop: ControlLoop, sensor: KeyboardSensor) -> None:
        stack = loop.stack
        loaded = stack.loaded
        spec = loaded.config.policy_runner or PolicyRunnerSpec()
        self.spec = spec
        self.loop = loop
        self.sensor = sensor
        self.threshold = spec.piano.press_threshold
        self.policy_dt = _policy_dt(loaded, spec, loop.period)
        self.song = _song(loaded, spec)
        self.tracker = KeyPressTracker()
        names = {i.name for i in stack.manager.list_controllers()}
        self._controller = (stack.manager.controller(spec.controller)
                            if spec.controller in names else None)
        self._publisher = stack.bus.publisher(spec.piano.key_state_topic, reliable(10))
        self._goal_publisher = stack.bus.publisher(GOAL_TOPIC, reliable(10))
        self._sub = stack.bus.subscribe(f"/{spec.controller}/command", self._on_command,
                                        reliable(10))
        self._last_grid: int | None = None
        self.episode_start: float | None = None
        self._ended = False
        n = len(sensor)
        self._down = np.zeros(n, dtype=bool)
        self._down_since = np.full(n, np.nan)
        self.presses: list[dict[str, Any]] = []
        if self.song is not None:
            song = self.song
            self._goal = np.zeros(song.keys)
            notes = np.asarray(sensor.notes) - song.first_note
            self._on_song = (notes >= 0) & (notes < song.keys)
            self._song_index = np.clip(notes, 0, song.keys - 1)
        self._goal_names = list(sensor.names)

    @classmethod
    def attach(cls, loop: ControlLoop) -> PianoSession | None:
        """A session hooked into ``loop`` when its hardware has a keyboard, else None."""
        sensor = sensor_of(loop.stack.hardware)
        if sensor is None:
            return None
        session = cls(loop, sensor)
        loop.before_update.append(session)
        return session

    def detach(self) -> None:
        """Stop publishing and scoring."""
        if self in self.loop.before_update:
            self.loop.before_update.remove(self)
        self._sub.close()

    def _on_command(self, msg: MITCommand) -> None:
        # Called from the bridge's thread: a single assignment, read by the control thread.
        if self.episode_start is None and not self._ended:
            self.episode_start = float(msg.header.stamp)

    def _active(self) -> bool:
        c = self._controller
        return c is not None and c.lifecycle_state.value == "active"

    def __call__(self, t: float) -> None:
        grid = policy_step(t, self.policy_dt)
        if grid == self._last_grid:
            return
        self._last_grid = grid
        sensor = self.sensor
        self._publisher.publish(sensor.message(t))
        start = self.episode_start
        if start is None or self._ended or t < start - 1e-9:
            return
        if not self._active():
            self._ended = True
            self._close_presses(t - start)
            return
        episode_time = t - start
        down = sensor.depression >= self.threshold
        self._track_presses(down, episode_time)
        if self.song is None:
            return
        self.song.goal_at(episode_time, self._goal)
        wanted = np.zeros(len(sensor), dtype=bool)
        wanted[self._on_song] = self._goal[self._song_index[self._on_song]] > 0.5
        self.tracker.update(wanted, down)
        self._goal_publisher.publish(JointState(Header(t), self._goal_names,
                                                wanted.astype(float), np.zeros(len(sensor)),
                                                np.zeros(len(sensor))))

    def _track_presses(self, down: np.ndarray, time: float) -> None:
        went_down = down & ~self._down
        came_up = self._down & ~down
        self._down_since[went_down] = time
        for i in np.flatnonzero(came_up):
            self.presses.append({"note": self.sensor.notes[i],
                                 "on": round(float(self._down_since[i]), 4),
                                 "off": round(time, 4)})
        self._down[:] = down

    def _close_presses(self, time: float) -> None:
        self._track_presses(np.zeros(len(self.sensor), dtype=bool), time)

    def summary(self) -> dict[str, Any]:
        """The run summary's ``piano`` object."""
        t = self.tracker
        held = [{"note": self.sensor.notes[i], "on": round(float(self._down_since[i]), 4),
                 "off": None} for i in np.flatnonzero(self._down)]
        presses = sorted(self.presses + held, key=lambda p: (p["on"], p["note"]))
        out: dict[str, Any] = {
            "key_state_topic": self.spec.piano.key_state_topic,
            "keys": [self.sensor.notes[0], self.sensor.notes[-1]],
            "episode_start_s": self.episode_start,
            "f1": t.f1, "precision": t.precision, "recall": t.recall,
            "notes_in_song": self.song.note_count if self.song is not None else None,
            "keys_pressed": len(presses),
            "steps": t.steps, "true_positives": t.true_positives,
            "false_positives": t.false_positives, "false_negatives": t.false_negatives,
            "presses": presses,
        }
        if self.song is not None:
            out["song"] = str(self.song.path)
        if self.episode_start is None:
            out["note"] = ("the runner never commanded its controller: no episode, nothing "
                           "scored")
        return out
