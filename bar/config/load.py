"""Load a robot file: YAML → positions → schema → cross-checks → :class:`LoadedConfig`.

:func:`check_file` returns every problem found; :func:`load_config` raises them all as one
:class:`~bar.errors.ConfigError`. A ROS 2 parameter file of controllers can be checked on
its own too (without a robot, so joint names and limits are not checked).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from bar.config.checks import (
    CM_PATH,
    Checker,
    check_controller_manager,
    check_controller_params,
    startup_controllers,
)
from bar.config.pydantic_errors import validation_problems
from bar.config.robot import ControllerManagerSpec, RobotConfig, RobotSpec
from bar.config.ros2_params import import_ros2_parameters, is_ros2_parameter_file
from bar.config.yaml_source import Positions, load_yaml
from bar.control import ControllerRegistry
from bar.controllers import default_registry
from bar.controllers.params import ControllerParams
from bar.errors import ConfigError, Problem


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


def _read(path: Path) -> tuple[Any, Positions, Checker]:
    try:
        data, positions = load_yaml(path)
    except ConfigError:
        raise
    return data, positions, Checker(positions)


def _merge_ros2_parameters(path: Path, data: dict[str, Any], checker: Checker) -> None:
    cm = data.get("controller_manager")
    if not isinstance(cm, dict) or not isinstance(cm.get("ros2_parameters"), str):
        return
    ros_path = (path.parent / cm["ros2_parameters"]).resolve()
    try:
        ros_data, ros_positions = load_yaml(ros_path)
    except ConfigError as exc:
        for p in exc.problems:
            checker.add((*CM_PATH, "ros2_parameters"), p.message)
        return
    section, problems = import_ros2_parameters(ros_data, ros_positions, checker.positions, CM_PATH)
    checker.problems += problems
    if cm.get("controllers"):
        checker.add(
            (*CM_PATH, "controllers"),
            "give controllers either here or in ros2_parameters, not both",
        )
    merged = {k: v for k, v in cm.items() if k != "ros2_parameters"}
    merged.update(section)
    data["controller_manager"] = merged


def check_file(
    path: str | Path, registry: ControllerRegistry | None = None
) -> tuple[LoadedConfig | None, list[Problem]]:
    """Check a robot file (or a ROS 2 parameter file); return it if valid, and all problems."""
    registry = registry or default_registry()
    path = Path(path)
    try:
        data, positions, checker = _read(path)
    except ConfigError as exc:
        return None, exc.problems
    if is_ros2_parameter_file(data):
        _check_ros2_file(data, positions, checker, registry)
        return None, checker.problems
    if not isinstance(data, dict):
        checker.add((), "a robot file must be a mapping with robot:, hardware:, controller_manager:")
        return None, checker.problems
    _merge_ros2_parameters(path, data, checker)

    config: RobotConfig | None = None
    try:
        config = RobotConfig.model_validate(data)
    except ValidationError as exc:
        checker.problems += validation_problems(exc, data, positions, (), RobotConfig)
    robot = config.robot if config else _robot_or_none(data)
    cm_raw = data.get("controller_manager")
    raw_controllers = cm_raw.get("controllers") if isinstance(cm_raw, dict) else None
    params = check_controller_params(
        checker, raw_controllers if isinstance(raw_controllers, dict) else {}, registry, robot
    )
    if config is None:
        return None, checker.problems
    check_controller_manager(checker, config.controller_manager, params, registry, robot)
    if checker.problems:
        return None, checker.problems
    startup = startup_controllers(config.controller_manager, params, registry, robot)
    return LoadedConfig(path, config, params, startup, positions, data), []


def _robot_or_none(data: dict[str, Any]) -> RobotSpec | None:
    try:
        return RobotSpec.model_validate(data.get("robot"))
    except ValidationError:
        return None


def _check_ros2_file(
    data: Any, positions: Positions, checker: Checker, registry: ControllerRegistry
) -> None:
    out = Positions(positions.file)
    section, problems = import_ros2_parameters(data, positions, out, CM_PATH)
    checker.problems += problems
    checker.positions = out
    try:
        cm = ControllerManagerSpec.model_validate(section)
    except ValidationError as exc:
        checker.problems += validation_problems(exc, section, out, CM_PATH, ControllerManagerSpec)
        return
    params = check_controller_params(checker, section.get("controllers", {}), registry, None)
    check_controller_manager(checker, cm, params, registry, None)


def load_config(path: str | Path, registry: ControllerRegistry | None = None) -> LoadedConfig:
    """Load a robot file or raise :class:`ConfigError` listing every problem."""
    loaded, problems = check_file(path, registry)
    if loaded is None:
        raise ConfigError(problems or [])
    return loaded
