"""Motor presets: real joint actuators' peak torque and top speed, for joint limits.

A robot file needs a velocity limit per joint, and an MJCF model carries none. ``bar init``
takes it from a preset: one named for the joint (``--motor``), else the preset matched by the
joint's effort limit with :func:`match_preset`: **the smallest preset whose peak torque
covers the effort; among presets of the same peak torque, the slowest** (a limit guessed
from torque alone errs towards tripping, not towards letting a joint run away). A joint
whose effort no preset covers keeps bar's default.

Every figure is at the actuator's output (after its gearbox), as MuJoCo models the joint.
Two kinds of figures, each entry saying which:

* **Robots' own actuators** (Unitree G1, H1, Go1, Booster T1): the vendor's published joint
  limits — for the G1 and Go1 mjlab's ``ElectricActuator`` constants
  (``mjlab/asset_zoo/robots/unitree_{g1,go1}/*_constants.py``, Unitree's figures; the G1's
  are its URDF's ``<limit effort velocity>``), for the H1 Unitree's
  ``unitree_ros/robots/h1_description/urdf/h1.urdf``, for the T1 Booster's
  ``booster_gym/resources/T1/T1_serial.urdf``.
* **MIT-mode motors** (Damiao DM, CubeMars AK, Mini Cheetah, RobStride RS): the torque and
  velocity ranges of the firmware's MIT frames — for DM, AK and Mini Cheetah the very table
  :mod:`bar.hardware.mit.motors` encodes frames with (so the two never disagree), for
  RobStride the ranges of its MIT mode as the RobStride libraries use them. A speed the
  frame cannot encode cannot be measured either, which makes the range the natural limit;
  it is not the datasheet's no-load speed (DM-J4340: 27 N m peak, 52 rpm at 24 V and 100 rpm
  at 48 V by its datasheet, against the ±8 rad/s, ±28 N m of its MIT range).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

from bar.hardware.mit.motors import PRESETS as MIT_MODELS


@dataclass(frozen=True, slots=True)
class MotorPreset:
    """One actuator: what it can give at the joint."""

    name: str
    family: str
    """The robot or vendor it belongs to (``unitree_g1``, ``damiao``, ...)."""
    peak_torque: float
    """N m at the output."""
    max_velocity: float
    """rad/s at the output."""
    source: str


_G1 = "mjlab unitree_g1/g1_constants.py (Unitree's G1 motor figures)"
_GO1 = "mjlab unitree_go1/go1_constants.py (Unitree's Go1 motor figures)"
_H1 = "unitree_ros h1_description/urdf/h1.urdf <limit>"
_T1 = "booster_gym resources/T1/T1_serial.urdf <limit>"
_RS = "RobStride MIT-mode ranges (V_MAX, T_MAX) as the RobStride libraries use them"


def _mit(family: str, name: str) -> MotorPreset:
    m = MIT_MODELS[name]
    return MotorPreset(name, family, m.torque_max, m.velocity_max, f"{m.source}, MIT range")


_ALL = (
    # Unitree G1: its four joint motors, and the parallel ankle/waist pairs of 5020s.
    MotorPreset("G1_4010", "unitree_g1", 5.0, 22.0, _G1),
    MotorPreset("G1_5020", "unitree_g1", 25.0, 37.0, _G1),
    MotorPreset("G1_5020x2", "unitree_g1", 50.0, 37.0, _G1 + ", ankle and waist (two 5020)"),
    MotorPreset("G1_7520_14", "unitree_g1", 88.0, 32.0, _G1),
    MotorPreset("G1_7520_22", "unitree_g1", 139.0, 20.0, _G1),
    # Unitree H1
    MotorPreset("H1_arm", "unitree_h1", 18.0, 20.0, _H1 + ": shoulder yaw, elbow"),
    MotorPreset("H1_ankle", "unitree_h1", 40.0, 9.0, _H1 + ": ankle, shoulder pitch and roll"),
    MotorPreset("H1_hip", "unitree_h1", 200.0, 23.0, _H1 + ": hips, torso"),
    MotorPreset("H1_knee", "unitree_h1", 300.0, 14.0, _H1),
    # Unitree Go1
    MotorPreset("GO1_hip", "unitree_go1", 23.7, 30.1, _GO1 + ": hip and thigh"),
    MotorPreset("GO1_knee", "unitree_go1", 35.55, 20.06, _GO1),
    # Booster T1
    MotorPreset("T1_head", "booster_t1", 7.0, 12.56, _T1),
    MotorPreset("T1_ankle_roll", "booster_t1", 15.0, 12.4, _T1),
    MotorPreset("T1_arm", "booster_t1", 18.0, 18.84, _T1),
    MotorPreset("T1_ankle_pitch", "booster_t1", 20.0, 18.8, _T1),
    MotorPreset("T1_waist", "booster_t1", 30.0, 10.88, _T1),
    MotorPreset("T1_hip", "booster_t1", 30.0, 10.9, _T1 + ": hip roll and yaw"),
    MotorPreset("T1_hip_pitch", "booster_t1", 45.0, 12.5, _T1),
    MotorPreset("T1_knee", "booster_t1", 60.0, 11.7, _T1),
    # MIT-mode motors sold on their own
    *(_mit("damiao", n) for n in ("DM4310", "DM4340", "DM6006", "DM8006", "DM8009", "DM10010L")),
    *(_mit("cubemars", n) for n in ("AK60-6", "AK80-9", "AK70-10", "AK10-9", "AK80-64")),
    _mit("mini_cheetah", "MINI_CHEETAH"),
    MotorPreset("RS00", "robstride", 14.0, 33.0, _RS),
    MotorPreset("RS01", "robstride", 17.0, 44.0, _RS),
    MotorPreset("RS02", "robstride", 17.0, 44.0, _RS),
    MotorPreset("RS03", "robstride", 60.0, 20.0, _RS),
    MotorPreset("RS04", "robstride", 120.0, 15.0, _RS),
)

MOTOR_PRESETS: dict[str, MotorPreset] = {p.name: p for p in _ALL}
"""Every preset by name."""
FAMILIES: dict[str, tuple[MotorPreset, ...]] = {
    f: tuple(p for p in _ALL if p.family == f) for f in dict.fromkeys(p.family for p in _ALL)
}
"""The presets of each robot or vendor: ``--motor unitree_g1`` matches among these only."""


def match_preset(effort: float, presets: Iterable[MotorPreset] | None = None
                 ) -> MotorPreset | None:
    """The smallest preset whose peak torque covers ``effort`` (N m); ties: the slowest.

    None when none does (or ``effort`` is not a positive number).
    """
    if not (math.isfinite(effort) and effort > 0):
        return None
    covering = [p for p in (_ALL if presets is None else presets)
                if p.peak_torque >= effort * (1 - 1e-9)]
    if not covering:
        return None
    return min(covering, key=lambda p: (p.peak_torque, p.max_velocity, p.name))


def presets_named(name: str) -> tuple[MotorPreset, ...] | None:
    """A preset (one) or a family (its presets) called ``name`` (case-insensitive), or None."""
    by_lower = {k.lower(): v for k, v in MOTOR_PRESETS.items()}
    if name.lower() in by_lower:
        return (by_lower[name.lower()],)
    families = {k.lower(): v for k, v in FAMILIES.items()}
    return families.get(name.lower())


def known_names() -> list[str]:
    """Preset and family names, for messages."""
    return [*FAMILIES, *MOTOR_PRESETS]


__all__ = ["FAMILIES", "MOTOR_PRESETS", "MotorPreset", "known_names", "match_preset",
           "presets_named"]
