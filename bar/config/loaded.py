"""What a load produces: :class:`LoadedConfig`, the robot file that passed every check."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bar.config.robot import RobotConfig, RobotSpec
from bar.controllers.params import ControllerParams
from bar.files.yaml_source import Positions


@dataclass
class LoadedConfig:
    """A robot file that passed every check, with each controller's validated params."""

    path: Path
    config: RobotConfig
    params: dict[str, ControllerParams]
    startup_controllers: list[str]
    positions: Positions
    raw: dict[str, Any] = field(repr=False, default_factory=dict)

    @property
    def robot(self) -> RobotSpec:
        """The robot section."""
        return self.config.robot
