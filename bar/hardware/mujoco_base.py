"""The floating base in MuJoCo: the simulated support (a gantry), and how the base moved.

A real humanoid is brought up hanging from a gantry; :class:`BaseWatch` gives the
simulation the same. The *support* is a weld (an equality constraint of MuJoCo, solved
with the rest of the physics at every step) from the base body to the world, holding the
base at its starting pose while the robot is soft and while standby runs. ``release``
turns it off once — by a script entry (``5.0:release``), or by a rule of the robot file
(``hardware.support.release_on_states``) — and the robot stands on its own feet, or not.

Every control tick it also follows the base: its lowest height, its largest tilt from its
starting orientation, how far it moved over the ground. The base has *fallen* when it is
lower than ``fall_height_fraction`` of its standing height (its height above the robot's
lowest point at start), or tilted past ``max_tilt`` from its starting orientation (the
safety monitor's limit, given by :meth:`SafetyMonitor.watch_base
<bar.safety.monitor.SafetyMonitor.watch_base>`). A base that drops further than the robot's
own height above its lowest point at start (plus half a metre) cannot be standing on
anything: that is a *free fall* (a model file without a floor). Either is a safety fault;
a free fall, or a fall the session did not expect (``expect_fall``), ends the run.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

FREE_FALL_MARGIN_M = 0.5
"""How far below the robot's own lowest point at start the base must drop to be falling
through empty space (no floor)."""


class BaseWatch:
    """Support weld and base motion of one floating-base simulation."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, body_id: int,
                 support_id: int | None, fall_height_fraction: float) -> None:
        self.model = model
        self.data = data
        self.body_id = body_id
        self.support_id = support_id
        self.released_at: float | None = None
        self.released_by = ""
        self.free_fall = ""
        self._start = np.zeros(3)
        self._inverse = np.array([1.0, 0.0, 0.0, 0.0])
        self._relative = np.zeros(4)
        self.standing_height = 0.0
        self.height_min = math.inf
        self.tilt_max = 0.0
        self.fall_height_fraction = fall_height_fraction
        self.max_tilt: float | None = None
        """Tilt (rad) from the starting orientation that is a fall; None: unchecked."""
        self.fall_height = -math.inf
        self.fall = ""
        """Why the base has fallen (the first time it did), or ``""``."""
        self.fell_at: float | None = None
        self.fall_value = math.nan
        """What the fall was judged by (the base's height, m, or its tilt, rad), and its limit."""
        self.fall_limit = math.nan
        self.fall_expected_at: float | None = None
        """When the session said a fall is expected from then on (``expect_fall``)."""

    @property
    def held(self) -> bool:
        """Whether the support is holding the base."""
        return self.support_id is not None and self.released_at is None

    def start(self) -> None:
        """Take the current (initial) state as the start, and hold the base where it is."""
        d, b = self.data, self.body_id
        self._start[:] = d.xpos[b]
        mujoco.mju_negQuat(self._inverse, d.xquat[b])
        subtree = self.model.body_rootid == self.model.body_rootid[b]
        geoms = subtree[self.model.geom_bodyid]
        lowest = (float(np.min(d.geom_xpos[geoms, 2] - self.model.geom_rbound[geoms]))
                  if geoms.any() else float(d.xpos[b, 2]))
        self.standing_height = max(float(d.xpos[b, 2]) - lowest, 0.0)
        self.height_min = float(d.xpos[b, 2])
        self.fall_height = lowest + self.fall_height_fraction * self.standing_height
        if self.support_id is not None:
            # Weld data: anchor (3, in the world's frame), then the world's pose in the base's
            # frame (position 3, quaternion 4), then torque scale.
            eq = self.model.eq_data[self.support_id]
            eq[0:3] = 0.0
            mujoco.mju_rotVecQuat(eq[3:6], -d.xpos[b], self._inverse)
            eq[6:10] = self._inverse
            eq[10] = 1.0
            d.eq_active[self.support_id] = 1

    def release(self, t: float, by: str) -> str:
        """Let go of the base (once); what happened, for the run's log."""
        if self.support_id is None:
            return "no support to release (hardware.support is not set)"
        if self.released_at is not None:
            return f"the support was already released at {self.released_at:.3f} s"
        self.data.eq_active[self.support_id] = 0
        self.released_at = t
        self.released_by = by
        return f"support released ({by})"

    def update(self, t: float) -> None:
        """Follow the base after a control period (a few scalar operations)."""
        d, b = self.data, self.body_id
        z = float(d.xpos[b, 2])
        if z < self.height_min:
            self.height_min = z
        mujoco.mju_mulQuat(self._relative, self._inverse, d.xquat[b])
        x, y = float(self._relative[1]), float(self._relative[2])
        tilt = math.acos(max(-1.0, min(1.0, 1.0 - 2.0 * (x * x + y * y))))
        if tilt > self.tilt_max:
            self.tilt_max = tilt
        if not self.fall:
            if z < self.fall_height:
                self._fell(t, z, self.fall_height, (
                    f"the robot fell at t = {t:.3f} s: its base is {z:.3f} m high, below "
                    f"{self.fall_height:.3f} m ({self.fall_height_fraction:g} of its standing "
                    f"height {self.standing_height:.3f} m; hardware.fall_height_fraction)"))
            elif self.max_tilt is not None and tilt > self.max_tilt:
                self._fell(t, tilt, self.max_tilt, (
                    f"the robot fell at t = {t:.3f} s: its base tilted {tilt:.3f} rad from its "
                    f"starting orientation (limit {self.max_tilt:g} rad, safety.max_tilt)"))
        drop = float(self._start[2]) - z
        if not self.free_fall and drop > self.standing_height + FREE_FALL_MARGIN_M:
            self.free_fall = (
                f"the robot is in free fall: at t = {t:.3f} s its base is {drop:.2f} m below "
                f"where it started, lower than its own feet were ({self.standing_height:.2f} m "
                "below the base); the model has no floor under it (use the model's scene file, "
                "which adds one, or add a ground plane)"
            )

    def _fell(self, t: float, value: float, limit: float, why: str) -> None:
        self.fall = why
        self.fell_at = t
        self.fall_value, self.fall_limit = value, limit

    def expect_fall(self, t: float) -> str:
        """From ``t`` on a fall is expected: still a safety fault, but it does not end the run."""
        if self.fall_expected_at is None:
            self.fall_expected_at = t
        return "a fall is expected from now on"

    @property
    def fell(self) -> bool:
        """Whether the base fell (height or tilt) or fell freely."""
        return bool(self.fall or self.free_fall)

    @property
    def unexpected_fall(self) -> str:
        """Why the run must end: a free fall, or a fall nobody expected; else ``""``."""
        if self.free_fall:
            return self.free_fall
        if self.fall and (self.fall_expected_at is None or self.fell_at is None
                          or self.fell_at < self.fall_expected_at):
            return self.fall + " (not expected: add T:expect_fall to the script if it is)"
        return ""

    def summary(self) -> dict[str, Any]:
        """The ``base`` object of the run summary."""
        d, b = self.data, self.body_id
        return {
            "fell": self.fell,
            "height_start_m": round(float(self._start[2]), 4),
            "height_min_m": round(self.height_min, 4),
            "tilt_max_rad": round(self.tilt_max, 4),
            "displacement_m": [round(float(d.xpos[b, 0] - self._start[0]), 4),
                               round(float(d.xpos[b, 1] - self._start[1]), 4)],
            "support": "weld" if self.support_id is not None else "none",
            "support_released_at_s": (None if self.released_at is None
                                      else round(self.released_at, 6)),
            "support_released_by": self.released_by or None,
            "fell_at_s": None if self.fell_at is None else round(self.fell_at, 6),
            "fall": self.fall or None,
            "fall_expected_from_s": (None if self.fall_expected_at is None
                                     else round(self.fall_expected_at, 6)),
            "free_fall": self.free_fall or None,
        }


def format_base(info: dict[str, Any]) -> str:
    """The summary table's lines about the base (``bar sim``)."""
    released = info["support_released_at_s"]
    support = ("none" if info["support"] == "none" else
               f"released at {released:.3f} s ({info['support_released_by']})"
               if released is not None else "held to the end")
    dx, dy = info["displacement_m"]
    fell = "FELL" if info["fell"] else "did not fall"
    lines = [f"base: {fell}; height {info['height_min_m']:.3f} m at lowest (started at "
             f"{info['height_start_m']:.3f} m), tilt up to {info['tilt_max_rad']:.3f} rad, "
             f"moved [{dx:.3f}, {dy:.3f}] m; support: {support}"]
    for key in ("fall", "free_fall"):
        if info.get(key):
            lines.append(f"  {info[key]}")
    if info.get("fall_expected_from_s") is not None:
        lines.append(f"  a fall was expected from {info['fall_expected_from_s']:.3f} s")
    return "\n".join(lines)


def release_markers(info: dict[str, Any] | None) -> list[tuple[float, str]]:
    """Plot markers: when the support was released."""
    if not info or info.get("support_released_at_s") is None:
        return []
    return [(float(info["support_released_at_s"]), "support released")]
