"""The ``mode_manager:`` section of the robot file: the seed's parameters and the chart.

Parameter names are the seed's (``tick_rate_hz``, ``controller_manager``, ``joy.*``); the
dotted ROS form (``joy.damp_button: 2``) is accepted as well as the nested one.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

DEFAULT_CHART = "../statecharts/mode_manager.yaml"


class JoyBindings(BaseModel):
    """Gamepad bindings, Xbox layout (A=0, B=1, X=2, Y=3, L1=4, R1=5, BACK=6)."""

    model_config = ConfigDict(extra="forbid")

    damp_button: int = Field(default=2, ge=0, description="DAMP (X).")
    quit_button: int = Field(default=6, ge=0, description="QUIT (BACK).")
    load_combo_remote: list[int] = Field(default=[4, 0], min_length=2, max_length=2,
                                         description="LOAD, remote-paired (L1+A).")
    load_combo_locomotion: list[int] = Field(default=[4, 1], min_length=2, max_length=2,
                                             description="LOAD, locomotion-paired (L1+B).")
    start_combo_remote: list[int] = Field(default=[5, 0], min_length=2, max_length=2,
                                          description="START_REMOTE (R1+A).")
    start_combo_locomotion: list[int] = Field(default=[5, 1], min_length=2, max_length=2,
                                              description="START_LOCOMOTION (R1+B).")
    button_count: int = Field(
        default=11, ge=1, description="bar: buttons the pad reports; bindings must be below it."
    )
    lost_timeout_s: float = Field(
        default=0.5, gt=0, description="bar: no /joy for this long means the pad is lost."
    )
    on_lost: Literal["damp", "none"] = Field(
        default="damp", description="bar: what a lost pad means (after one was seen)."
    )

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


class ModeManagerParams(BaseModel):
    """Parameters of the mode manager."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    tick_rate_hz: float = Field(default=50.0, gt=0, description="Timer rate, Hz.")
    controller_manager: str = Field(default="/controller_manager", description="CM namespace.")
    statechart: str = Field(
        default=DEFAULT_CHART, description="The chart file, relative to the robot file."
    )
    standby_state_topic: str = Field(
        default="/standby_controller/state", description="bar: where StandbyState comes from."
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
