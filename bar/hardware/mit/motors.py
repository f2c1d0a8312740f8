"""Motor models: the MIT-mode ranges each firmware encodes its fields in.

A command field is a fraction of its range (16 or 12 bits), so the master must use the
same ranges as the motor's firmware or every value is scaled wrongly. Ranges depend on the
firmware version (Damiao motors even store them in registers PMAX/VMAX/TMAX, RID 21–23),
so every figure here is a default: a robot file can override any of them for one motor
(``hardware.motors[i].torque_max: 40``) or for a whole model (``hardware.models:``).

Position, velocity and torque ranges are symmetric (±max); kp and kd go from 0 to max.

Sources of the figures:

* **AK series (CubeMars)**: ``MIT_Params`` of neurobionics/TMotorCANControl
  (``src/TMotorCANControl/mit_can.py``), whose authors took them from the CubeMars
  datasheets and checked AK80-9 on hardware: P ±12.5 rad, kp 0–500, kd 0–5 for all;
  V/T: AK80-9 ±50/±18, AK10-9 ±50/±65, AK60-6 ±50/±15, AK70-10 ±50/±25, AK80-64 ±8/±144.
  Older AK firmware uses other velocity ranges (e.g. ±46.57 rad/s for AK10-9 at 48 V in
  IHMC's ``TMotorAK109Parameters``): check yours and override.
* **DM series (Damiao)**: ``Limit_Param`` of cmjang/DM_Control_Python (``DM_CAN.py``),
  the vendor's reference Python library: PMAX/VMAX/TMAX DM4310 12.5/30/10, DM4340
  12.5/8/28, DM6006 12.5/45/20, DM8006 12.5/45/40, DM8009 12.5/45/54, DM10010L 12.5/25/200;
  kp 0–500 and kd 0–5 (``controlMIT``). Later revisions list DM4340 at 10 rad/s and DM6006
  at 12 N m: the motor's own registers are authoritative.
* **MINI_CHEETAH**: Ben Katz's motor controller firmware and SPIne master (P ±12.5,
  V ±65, kp 0–500, kd 0–5, T ±18), the reference the protocol comes from.

``max_temperature_c`` is bar's own conservative default, not a datasheet figure: the
driver treats a reported temperature at or above it as a fault before the firmware's own
protection trips. The 6-byte Mini Cheetah form reports no temperature.
"""

from __future__ import annotations

from dataclasses import dataclass

from bar.hardware.mit.codec import ReplyFormat


@dataclass(frozen=True, slots=True)
class MotorModel:
    """One motor model's ranges and reply form."""

    name: str
    reply_format: ReplyFormat
    position_max: float
    """rad, ±."""
    velocity_max: float
    """rad/s, ±."""
    kp_max: float
    """N m/rad, from 0."""
    kd_max: float
    """N m s/rad, from 0."""
    torque_max: float
    """N m, ±."""
    max_temperature_c: float | None
    """Reported temperature (°C) treated as a fault; None: the form reports none."""
    source: str


_AK = "neurobionics/TMotorCANControl MIT_Params (CubeMars datasheet)"
_DM = "cmjang/DM_Control_Python DM_CAN.py Limit_Param (Damiao)"
_AK_TEMP = 80.0
_DM_TEMP = 80.0


def _ak(name: str, v: float, t: float) -> MotorModel:
    return MotorModel(name, ReplyFormat.CUBEMARS, 12.5, v, 500.0, 5.0, t, _AK_TEMP, _AK)


def _dm(name: str, v: float, t: float) -> MotorModel:
    return MotorModel(name, ReplyFormat.DAMIAO, 12.5, v, 500.0, 5.0, t, _DM_TEMP, _DM)


PRESETS: dict[str, MotorModel] = {
    m.name: m
    for m in (
        _ak("AK80-9", 50.0, 18.0),
        _ak("AK10-9", 50.0, 65.0),
        _ak("AK70-10", 50.0, 25.0),
        _ak("AK60-6", 50.0, 15.0),
        _ak("AK80-64", 8.0, 144.0),
        _dm("DM4310", 30.0, 10.0),
        _dm("DM4340", 8.0, 28.0),
        _dm("DM6006", 45.0, 20.0),
        _dm("DM8006", 45.0, 40.0),
        _dm("DM8009", 45.0, 54.0),
        _dm("DM10010L", 25.0, 200.0),
        MotorModel("MINI_CHEETAH", ReplyFormat.MIT6, 12.5, 65.0, 500.0, 5.0, 18.0, None,
                   "Ben Katz motor controller firmware / SPIne (MIT Mini Cheetah)"),
    )
}
"""Every built-in model by name."""


def known_models(extra: dict[str, MotorModel] | None = None) -> list[str]:
    """Names of the built-in models and of ``extra`` ones, sorted."""
    return sorted({*PRESETS, *(extra or {})})
