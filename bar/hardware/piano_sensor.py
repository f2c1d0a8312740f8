"""Key states of a simulated keyboard: each key joint's depression, normalised to [0, 1].

:class:`KeyboardSensor` finds the hinge joints named ``key_<MIDI note>`` in a compiled
MuJoCo model (the keyboard of :mod:`bar.hardware.piano_keyboard`, or any model that names
its key joints that way and gives them a range). They are not robot joints: bar never
commands them and they are not in the robot's joint table. ``read`` writes each key's
position divided by its range's upper end (0 at rest, 1 bottomed out), in note order, into
a preallocated array; ``message`` wraps it as the JointState the piano runner reads on
``policy_runner.piano.key_state_topic``.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from bar.hardware.piano_keyboard import KEY_NAME_PREFIX
from bar.msgs import Header, JointState


class KeyboardSensor:
    """The key joints of a MuJoCo model, read as depressions in [0, 1]."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData,
                 prefix: str = KEY_NAME_PREFIX) -> None:
        found: list[tuple[int, int, float]] = []
        for j in range(model.njnt):
            name = model.joint(j).name
            if not name.startswith(prefix) or model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
                continue
            try:
                note = int(name[len(prefix):])
            except ValueError:
                continue
            top = float(model.jnt_range[j][1])
            if not model.jnt_limited[j] or top <= 0:
                continue  # a key without a stop has no "fully down"
            found.append((note, int(model.jnt_qposadr[j]), top))
        found.sort()
        self.data = data
        self.notes = [n for n, _, _ in found]
        self.names = [f"{prefix}{n}" for n in self.notes]
        self._qpos = np.array([a for _, a, _ in found], dtype=np.intp)
        self._scale = np.array([1.0 / t for _, _, t in found])
        self.depression = np.zeros(len(found))

    def __len__(self) -> int:
        return len(self.notes)

    @classmethod
    def find(cls, model: mujoco.MjModel, data: mujoco.MjData) -> KeyboardSensor | None:
        """The model's keyboard, or None when it has no key joints."""
        sensor = cls(model, data)
        return sensor if len(sensor) else None

    def read(self) -> NDArray[np.float64]:
        """Depressions now, clipped to [0, 1] (the stops are soft)."""
        d = self.depression
        self.data.qpos.take(self._qpos, out=d)
        d *= self._scale
        np.clip(d, 0.0, 1.0, out=d)
        return d

    def message(self, stamp: float) -> JointState:
        """The key state as a JointState (a new message: it crosses threads)."""
        return JointState(Header(stamp), self.names, self.read().copy(), np.zeros(len(self)),
                          np.zeros(len(self)))

    def pressed(self, threshold: float = 0.5) -> list[int]:
        """Notes down now."""
        d = self.read()
        return [n for n, v in zip(self.notes, d, strict=True) if v >= threshold]

    def __repr__(self) -> str:  # pragma: no cover - debugging aid
        return f"KeyboardSensor({self.notes[0]}..{self.notes[-1]})" if self.notes else "Keys()"


def sensor_of(hardware: Any) -> KeyboardSensor | None:
    """The keyboard sensor of ``hardware`` (MuJoCo hardware with key joints), else None."""
    sensor = getattr(hardware, "keyboard", None)
    return sensor if isinstance(sensor, KeyboardSensor) else None
