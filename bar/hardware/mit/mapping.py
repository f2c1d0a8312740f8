"""Joint ↔ motor: which motor drives each joint, and the conversion between the two spaces.

A motor entry of the robot file names its joint, its bus and CAN ids, its model, and how
it is mounted::

    q_joint   = direction · (q_motor − zero_offset) / gear_ratio
    dq_joint  = direction · dq_motor / gear_ratio
    tau_joint = direction · tau_motor · gear_ratio
    kp_motor  = kp_joint / gear_ratio²          kd_motor = kd_joint / gear_ratio²

``zero_offset`` is the motor's position reading (rad, motor space) when the joint is at its
zero; ``direction`` is −1 when the motor turns the other way from the joint; ``gear_ratio``
is an *external* reduction between the motor's output and the joint (motor turns per joint
turn; the AK80-9's own 9:1 is already inside its reported position). The gains transform
so that the law ``tau = kp (q* − q) + kd (dq* − dq) + tau_ff`` means the same in both
spaces. Every conversion is a handful of numpy operations over all motors at once.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from bar.control.interfaces import DAMPING, EFFORT, POSITION, STIFFNESS, VELOCITY
from bar.hardware.mit.codec import FORMAT_CODES, Ranges, ReplyFormat
from bar.hardware.mit.motors import PRESETS, MotorModel
from bar.spec import StrictSpec

FloatArray = NDArray[np.float64]
MAX_STANDARD_ID = 0x7FF


class RangeOverrides(StrictSpec):
    """Fields that override a model's figures (absent: the model's value)."""

    position_max: float | None = Field(default=None, gt=0, le=1000,
                                       description="± rad, (0, 1000].")
    velocity_max: float | None = Field(default=None, gt=0, le=10_000,
                                       description="± rad/s, (0, 10000].")
    kp_max: float | None = Field(default=None, gt=0, le=100_000,
                                 description="N m/rad, from 0; (0, 100000].")
    kd_max: float | None = Field(default=None, gt=0, le=10_000,
                                 description="N m s/rad, from 0; (0, 10000].")
    torque_max: float | None = Field(default=None, gt=0, le=100_000,
                                     description="± N m, (0, 100000].")
    max_temperature_c: float | None = Field(
        default=None, gt=0, le=300,
        description="A reported temperature at or above this is a fault, °C, (0, 300].",
    )

    def apply(self, model: MotorModel, name: str | None = None) -> MotorModel:
        """``model`` with these overrides."""
        changes = {k: v for k, v in self.model_dump(exclude_none=True).items()
                   if k in MotorModel.__dataclass_fields__}
        if name is not None:
            changes["name"] = name
        return replace(model, **changes) if changes else model


class ModelSpec(RangeOverrides):
    """An entry of ``hardware.models``: a new model, or a preset with other figures."""

    base: str | None = Field(
        default=None,
        description="Preset to start from (default: the preset of the same name, if any).",
    )
    reply_format: ReplyFormat | None = Field(
        default=None, description="mit6, damiao or cubemars (required for a new model)."
    )

    def build(self, name: str) -> MotorModel:
        """The model this entry defines; raise ValueError if it is incomplete."""
        base_name = self.base or name
        base = PRESETS.get(base_name)
        if base is None and self.base is not None:
            raise ValueError(f"model {name}: base {self.base!r} is not a preset; "
                             f"presets: {', '.join(sorted(PRESETS))}")
        if base is None:
            missing = [f for f in ("reply_format", "position_max", "velocity_max", "kp_max",
                                   "kd_max", "torque_max") if getattr(self, f) is None]
            if missing:
                raise ValueError(f"model {name} is not a preset, so it needs {', '.join(missing)}"
                                 " (or base: PRESET)")
            base = MotorModel(name, self.reply_format or ReplyFormat.MIT6, 0.0, 0.0, 0.0, 0.0,
                              0.0, None, "robot file")
        model = self.apply(base, name)
        if self.reply_format is not None:
            model = replace(model, reply_format=self.reply_format)
        return model


class MotorSpec(RangeOverrides):
    """One motor of ``hardware.motors``: the joint it drives, where it is, what it is."""

    joint: str = Field(min_length=1, description="The robot joint this motor drives.")
    bus: str = Field(min_length=1, description="The CAN channel, e.g. can0.")
    can_id: int = Field(ge=1, le=MAX_STANDARD_ID, description="The motor's CAN id (commands).")
    reply_id: int | None = Field(
        default=None, ge=0, le=MAX_STANDARD_ID,
        description="CAN id its replies come on (Damiao master id; default can_id + 0x10 for "
        "Damiao, 0 for the others).",
    )
    model: str = Field(min_length=1, description="A preset name or an entry of hardware.models.")
    direction: Literal[1, -1] = Field(
        default=1, description="−1: the motor turns against the joint."
    )
    zero_offset: float = Field(
        default=0.0, ge=-1000, le=1000, description="Motor reading at joint zero, rad, ±1000."
    )
    gear_ratio: float = Field(
        default=1.0, ge=0.01, le=1000, description="Motor turns per joint turn, [0.01, 1000]."
    )


@dataclass(frozen=True, slots=True)
class Motor:
    """A motor entry with its model resolved and its joint's index in robot order."""

    joint: str
    index: int
    bus: str
    can_id: int
    reply_id: int
    model: MotorModel
    direction: int
    zero_offset: float
    gear_ratio: float

    @property
    def label(self) -> str:
        """How messages name this motor."""
        return f"{self.joint} ({self.bus} id 0x{self.can_id:02X} {self.model.name})"

    @property
    def id_byte(self) -> int:
        """What byte 0 of its replies identifies it by (Damiao: only the low nibble)."""
        if self.model.reply_format is ReplyFormat.DAMIAO:
            return self.can_id & 0xF
        return self.can_id & 0xFF

    def reply_keys(self) -> list[tuple[int, int]]:
        """Every (arbitration id, byte 0) a reply of this motor can have."""
        if self.model.reply_format is ReplyFormat.DAMIAO:
            return [(self.reply_id, (state << 4) | self.id_byte) for state in range(16)]
        return [(self.reply_id, self.id_byte)]


def default_reply_id(can_id: int, fmt: ReplyFormat) -> int:
    """Damiao convention: master id = can id + 0x10; Mini Cheetah and CubeMars: 0."""
    return can_id + 0x10 if fmt is ReplyFormat.DAMIAO else 0


def resolve_model(name: str, models: dict[str, MotorModel]) -> MotorModel | None:
    """A model by name: the robot file's own entries first, then the presets."""
    return models.get(name) or PRESETS.get(name)


def resolve_motor(spec: MotorSpec, index: int, models: dict[str, MotorModel]) -> Motor:
    """A motor entry → :class:`Motor` (its model must exist)."""
    base = resolve_model(spec.model, models)
    if base is None:
        raise ValueError(f"unknown motor model {spec.model!r}")
    model = spec.apply(base)
    reply_id = spec.reply_id
    if reply_id is None:
        reply_id = default_reply_id(spec.can_id, model.reply_format)
    return Motor(spec.joint, index, spec.bus, spec.can_id, reply_id, model, spec.direction,
                 spec.zero_offset, spec.gear_ratio)


class MotorMap:
    """Every motor in robot joint order, as arrays; converts between the two spaces."""

    def __init__(self, motors: Sequence[Motor]) -> None:
        self.motors = list(motors)
        n = len(self.motors)
        self.n = n
        self.direction = np.array([m.direction for m in motors], dtype=np.float64)
        self.gear = np.array([m.gear_ratio for m in motors], dtype=np.float64)
        self.gear2 = self.gear * self.gear
        self.offset = np.array([m.zero_offset for m in motors], dtype=np.float64)
        self._dg = self.direction * self.gear
        self._d_over_g = self.direction / self.gear
        self.ranges = Ranges.symmetric(
            [m.model.position_max for m in motors], [m.model.velocity_max for m in motors],
            [m.model.kp_max for m in motors], [m.model.kd_max for m in motors],
            [m.model.torque_max for m in motors], n=n,
        )
        self.formats = np.array([FORMAT_CODES[m.model.reply_format] for m in motors],
                                dtype=np.int8)
        self.max_temperature = np.array(
            [np.inf if m.model.max_temperature_c is None else m.model.max_temperature_c
             for m in motors])
        self._p = np.zeros(n)
        self._v = np.zeros(n)
        self._kp = np.zeros(n)
        self._kd = np.zeros(n)
        self._t = np.zeros(n)

    # ------------------------------------------------------------------ commands
    def commands_to_motor(
        self, commands: NDArray[np.float64]
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Joint-space commands (joints × 5) → motor-space p, v, kp, kd, t (reused buffers)."""
        p, v, kp, kd, t = self._p, self._v, self._kp, self._kd, self._t
        np.multiply(commands[:, POSITION], self._dg, out=p)
        p += self.offset
        np.multiply(commands[:, VELOCITY], self._dg, out=v)
        np.divide(commands[:, STIFFNESS], self.gear2, out=kp)
        np.divide(commands[:, DAMPING], self.gear2, out=kd)
        np.multiply(commands[:, EFFORT], self._d_over_g, out=t)
        return p, v, kp, kd, t

    def commands_to_joint(
        self,
        p: NDArray[np.floating],
        v: NDArray[np.floating],
        kp: NDArray[np.floating],
        kd: NDArray[np.floating],
        t: NDArray[np.floating],
    ) -> NDArray[np.float64]:
        """Motor-space commands → joint-space commands (joints × 5), a new array."""
        out = np.empty((self.n, 5))
        out[:, POSITION] = (np.asarray(p, dtype=np.float64) - self.offset) / self._dg
        out[:, VELOCITY] = np.asarray(v, dtype=np.float64) / self._dg
        out[:, STIFFNESS] = np.asarray(kp, dtype=np.float64) * self.gear2
        out[:, DAMPING] = np.asarray(kd, dtype=np.float64) * self.gear2
        out[:, EFFORT] = np.asarray(t, dtype=np.float64) / self._d_over_g
        return out

    # -------------------------------------------------------------------- states
    def state_to_joint(
        self,
        index: NDArray[np.intp] | slice,
        p: NDArray[np.floating],
        v: NDArray[np.floating],
        t: NDArray[np.floating],
        position: FloatArray,
        velocity: FloatArray,
        effort: FloatArray,
    ) -> None:
        """Write the joint-space state of the motors at ``index`` into the three arrays."""
        if isinstance(index, slice):  # every motor: in place, no temporaries kept
            np.subtract(p, self.offset, out=position)
            position /= self._dg
            np.divide(v, self._dg, out=velocity)
            np.multiply(t, self._dg, out=effort)
            return
        dg = self._dg[index]
        position[index] = (p - self.offset[index]) / dg
        velocity[index] = v / dg
        effort[index] = t * dg

    def state_to_motor(
        self, q: NDArray[np.floating], dq: NDArray[np.floating], tau: NDArray[np.floating]
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Joint-space state of every joint → motor-space p, v, t (new arrays)."""
        q = np.asarray(q, dtype=np.float64)
        return (q * self._dg + self.offset, np.asarray(dq, dtype=np.float64) * self._dg,
                np.asarray(tau, dtype=np.float64) / self._dg)
