
"""The ``mode_manager:`` section of the robot file: the seed's parameters and the chart.

Parameter names are the seed's (``tick_rate_hz``, ``controller_manager``, ``joy.*``); the
dotted ROS form (``joy.damp_button: 2``) is accepted as well as the nested one.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Field, field_validator, model_validator

from bar.spec import StrictSpec
from bar.topics import CONTROLLER_MANAGER_NAMESPACE, STANDBY_STATE

DEFAULT_CHART = "../statecharts/mode_manager.yaml"
Button = Annotated[int, Field(ge=0, le=255)]
"""A gamepad button index."""
VelocityKey = Literal["lin_vel_x", "lin_vel_y", "ang_vel_z"]
"""The velocity command's components, in order, as IsaacLab/mjlab name their ranges."""
Range = Annotated[list[Annotated[float, Field(ge=-10, le=10)]],
                  Field(min_length=2, max_length=2)]
"""[low, high] of one velocity component (m/s or rad/s)."""


class JoyBindings(StrictSpec):
    """Gamepad bindings, Xbox layout (A=0, B=1, X=2, Y=3, L1=4, R1=5, BACK=6)."""

    damp_button: int = Field(default=2, ge=0, le=255, description="DAMP (X), [0, 255].")
    quit_button: int = Field(default=6, ge=0, le=255, description="QUIT (BACK), [0, 255].")
    load_combo_remote: list[Button] = Field(default=[4, 0], min_length=2, max_length=2,
                                         description="LOAD, remote-paired (L1+A).")
    load_combo_locomotion: list[Button] = Field(default=[4, 1], min_length=2, max_length=2,
                                             description="LOAD, locomotion-paired (L1+B).")
    start_combo_remote: list[Button] = Field(default=[5, 0], min_length=2, max_length=2,
                                          description="START_REMOTE (R1+A).")
    start_combo_locomotion: list[Button] = Field(default=[5, 1], min_length=2, max_length=2,
                                              description="START_LOCOMOTION (R1+B).")
    button_count: int = Field(
        default=11, ge=1, le=256,
        description="bar: buttons the pad reports, [1, 256]; bindings must be below it.",
    )
    lost_timeout_s: float = Field(
        default=0.5, ge=0.01, le=10,
        description="bar: no /joy for this long (s, [0.01, 10]) means the pad is lost.",
    )
    on_lost: Literal["damp", "none"] = Field(
        default="damp", description="bar: what a lost pad means (after one was seen)."
    )
    velocity_axes: list[Annotated[int, Field(ge=-1, le=63)]] = Field(
        default=[1, 0, 3], min_length=3, max_length=3,
        description="bar: the axes giving [vx, vy, yaw_rate] (left stick up, left stick "
                    "left, right stick left); -1: that component is not on the pad.",
    )
    velocity_signs: list[Literal[-1, 1]] = Field(
        default=[1, 1, 1], min_length=3, max_length=3,
        description="bar: -1 flips an axis (Joy axes are positive left and up).",
    )
    velocity_deadzone: float = Field(
        default=0.1, ge=0, le=0.9,
        description="bar: |axis| below this reads 0; above, the rest is rescaled to [0, 1].",
    )
    velocity_ranges: dict[VelocityKey, Range] | None = Field(
        default=None,
        description="bar: [low, high] of lin_vel_x (m/s), lin_vel_y (m/s), ang_vel_z "
                    "(rad/s): full stick and the clamp of every command; none: the "
                    "policy's command_ranges.",
    )

    @field_validator("velocity_ranges")
    @classmethod
    def _ranges_ordered(cls, ranges: dict[str, list[float]] | None) -> Any:
        for key, (low, high) in (ranges or {}).items():
            if low > high:
                raise ValueError(f"{key} [{low}, {high}] must have low <= high")
        return ranges

    def singles(self) -> dict[str, int]:
        """Single-button bindings by intent."""
        return {"damp": self.damp_button, "quit": self.quit_button}

    def combos(self) -> list[tuple[str, str, tuple[int, int]]]:
        """(parameter, intent, buttons) of every combo."""
        return [
            ("load_combo_remote", "load", (self.load_combo_remote[0], self.load_combo_remote[1])),
            ("load_combo_locomotion", "load",
             (self.load_combo_locomotion[0], self.load_combo_locomotion[1])),
            ("start_combo_remote", "start_remote",
             (self.start_combo_remote[0], self.start_combo_remote[1])),
            ("start_combo_locomotion", "start_locomotion",
             (self.start_combo_locomotion[0], self.start_combo_locomotion[1])),
        ]


class ModeManagerParams(StrictSpec):
    """Parameters of the mode manager."""

    tick_rate_hz: float = Field(
        default=50.0, ge=1, le=1000,
        description="Timer rate, Hz, [1, 1000] (and at most the control rate).",
    )
    controller_manager: str = Field(default=CONTROLLER_MANAGER_NAMESPACE,
                                    description="CM namespace.")
    statechart: str = Field(
        default=DEFAULT_CHART, description="The chart file, relative to the robot file."
    )
    standby_state_topic: str = Field(
        default=STANDBY_STATE.name, description="bar: where StandbyState comes from."
    )
    joy: JoyBindings = Field(default_factory=JoyBindings)
    manual_switching: bool = Field(
        default=False,
        description="bar: allow `bar controllers switch` on a running stack (through the chart).",
    )

    @model_validator(mode="before")
    @classmethod
    def _dotted_keys(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        out: dict[str, Any] = {}
        for key, value in data.items():
            if isinstance(key, str) and key.startswith("joy."):
                out.setdefault("joy", {})[key[4:]] = value
            else:
                out[key] = value
        return out
