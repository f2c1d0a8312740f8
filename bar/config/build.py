"""Stage 5 of a load: a file that passed every check becomes a :class:`LoadedConfig`.

What the rest of bar reads (:class:`~bar.config.loaded.LoadedConfig`): the validated file,
each controller's validated params, and the controllers activated at start (as listed, or
the broadcasters and zero torque).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bar.config.loaded import LoadedConfig
from bar.config.robot import ControllerManagerSpec, RobotConfig, RobotSpec
from bar.config.schema import claims_commands
from bar.control import ControllerRegistry
from bar.controllers.params import ControllerParams
from bar.files.yaml_source import Positions

__all__ = ["DEFAULT_STARTUP", "LoadedConfig", "build", "startup_controllers"]

DEFAULT_STARTUP = "zero_torque_controller"
"""The controller active at start when ``startup_controllers`` is not given."""


def startup_controllers(
    cm: ControllerManagerSpec,
    params: dict[str, ControllerParams],
    registry: ControllerRegistry,
    robot: RobotSpec | None,
) -> list[str]:
    """The controllers activated at start: as listed, or broadcasters + zero torque."""
    if cm.startup_controllers is not None:
        return list(cm.startup_controllers)
    out = []
    raw = {n: {"type": s.type} for n, s in cm.controllers.items()}
    for name in cm.controllers:
        if name not in params or robot is None:
            continue
        if not claims_commands(raw, params, name, registry, robot):
            out.append(name)
    if DEFAULT_STARTUP in cm.controllers:
        out.append(DEFAULT_STARTUP)
    return out


def build(path: Path, config: RobotConfig, params: dict[str, ControllerParams],
          registry: ControllerRegistry, positions: Positions,
          data: dict[str, Any]) -> LoadedConfig:
    """The loaded file (every check passed)."""
    startup = startup_controllers(config.controller_manager, params, registry, config.robot)
    return LoadedConfig(path, config, params, startup, positions, data)
