"""Load a robot file: YAML → positions → schema → cross-checks → :class:`LoadedConfig`.

:func:`check_file` returns every problem found; :func:`load_config` raises them all as one
:class:`~bar.errors.ConfigError`. A ROS 2 parameter file of controllers can be checked on
its own too (without a robot, so joint names and limits are not checked).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import TypeAdapter, ValidationError

from bar.config.checks import (
    CM_PATH,
    Checker,
    check_controller_manager,
    check_controller_params,
    check_robot_joints,
    lenient_controller_manager,
    startup_controllers,
)
from bar.config.pydantic_errors import validation_problems
from bar.config.robot import ControllerManagerSpec, JointSpec, RobotConfig, RobotSpec
from bar.config.ros2_params import (
    ROS_KEY,
    import_ros2_parameters,
    is_ros2_parameter_file,
    node_name,
)
from bar.config.yaml_source import KeyPath, Positions, load_yaml
from bar.control import ControllerRegistry
from bar.controllers import default_registry
from bar.controllers.params import DEFER_CHECKS, ControllerParams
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


@dataclass
class _Merged:
    """What merging a ROS 2 parameter file into the robot file left to check."""

    controllers_known: bool = True
    """False when the ROS file could not be read: checks of the controller set are skipped."""
    unchecked: set[str] = field(default_factory=set)
    """Controllers whose parameter section in the ROS file is malformed."""


def _ros2_path(path: Path, relative: str) -> tuple[Path, str]:
    """The ROS file named in ``path`` (relative to it), and how to name it in messages."""
    ros_path = path.parent / relative
    shown = os.path.normpath(ros_path)
    if Path(shown).resolve() != ros_path.resolve():  # a symbolic link on the way
        shown = str(ros_path.resolve())
    return ros_path, shown


def _merge_ros2_parameters(path: Path, data: dict[str, Any], checker: Checker) -> _Merged:
    cm = data.get("controller_manager")
    if not isinstance(cm, dict) or not isinstance(cm.get("ros2_parameters"), str):
        return _Merged()
    where: KeyPath = (*CM_PATH, "ros2_parameters")
    if not cm["ros2_parameters"].strip():
        checker.add(where, "is empty; give the path of a ROS 2 parameter file")
        return _Merged(controllers_known=False)
    if cm.get("controllers"):
        checker.add(
            (*CM_PATH, "controllers"),
            "give controllers either here or in ros2_parameters, not both",
        )
    ros_path, shown = _ros2_path(path, cm["ros2_parameters"])
    try:
        ros_data, ros_positions = load_yaml(ros_path, name=shown)
    except ConfigError as exc:
        for p in exc.problems:
            if p.location is None:  # could not be opened: say so where it is named
                checker.add(where, p.message)
            else:  # a problem inside the ROS file points into it
                checker.problems.append(p)
        return _Merged(controllers_known=False)
    imported = import_ros2_parameters(ros_data, ros_positions, checker.positions, CM_PATH)
    checker.problems += imported.problems
    if not imported.section:
        return _Merged(controllers_known=False)
    merged = {k: v for k, v in cm.items() if k != "ros2_parameters"}
    merged.update(imported.section)
    data["controller_manager"] = merged
    return _Merged(unchecked=imported.unchecked)


def check_file(
    path: str | Path, registry: ControllerRegistry | None = None
) -> tuple[LoadedConfig | None, list[Problem]]:
    """Check a robot file (or a ROS 2 parameter file); return it if valid, and all problems.

    Problems come in reading order: those of ``path`` by line and column, then those of the
    ROS 2 parameter file it names.
    """
    path = Path(path)
    loaded, problems = _check_file(path, registry or default_registry())
    return loaded, in_reading_order(problems, str(path))


def in_reading_order(problems: list[Problem], first_file: str) -> list[Problem]:
    """``problems`` sorted by file (``first_file`` first), line and column; stable otherwise."""

    def key(p: Problem) -> tuple[bool, bool, str, int, int]:
        loc = p.location
        if loc is None:
            return (False, False, "", 0, 0)
        return (True, loc.file != first_file, loc.file, loc.line, loc.column)

    return sorted(problems, key=key)


def _check_file(
    path: Path, registry: ControllerRegistry
) -> tuple[LoadedConfig | None, list[Problem]]:
    try:
        data, positions, checker = _read(path)
    except ConfigError as exc:
        return None, exc.problems
    if is_ros2_parameter_file(data):
        _check_ros2_file(data, positions, checker, registry)
        return None, checker.problems
    if not isinstance(data, dict):
        checker.add((), f"{_what_is(data)}; {EXPECTED_LAYOUT}")
        return None, checker.problems
    merged = _merge_ros2_parameters(path, data, checker)

    config: RobotConfig | None = None
    try:
        config = RobotConfig.model_validate(data, context={DEFER_CHECKS: True})
    except ValidationError as exc:
        checker.problems += validation_problems(exc, data, positions, (), RobotConfig)
    check_robot_joints(checker, data.get("robot"))
    robot = config.robot if config else _robot_or_none(data)
    cm_raw = data.get("controller_manager")
    raw_controllers = cm_raw.get("controllers") if isinstance(cm_raw, dict) else None
    if not isinstance(raw_controllers, dict):
        raw_controllers = {}
    params = check_controller_params(
        checker,
        {k: v for k, v in raw_controllers.items() if k not in merged.unchecked},
        registry,
        robot,
    )
    if not merged.controllers_known or not isinstance(cm_raw, dict):
        return None, checker.problems
    cm = config.controller_manager if config else lenient_controller_manager(cm_raw)
    check_controller_manager(checker, cm, params, registry, robot)
    if config is None or checker.problems:
        return None, checker.problems
    startup = startup_controllers(config.controller_manager, params, registry, robot)
    return LoadedConfig(path, config, params, startup, positions, data), []


EXPECTED_LAYOUT = "a robot file is a mapping with robot:, hardware: and controller_manager:"


def _what_is(data: Any) -> str:
    if data is None:
        return "the file is empty"
    if isinstance(data, list):
        return "the file holds a list"
    return f"the file holds a single value ({data!r})"


def _robot_or_none(data: dict[str, Any]) -> RobotSpec | None:
    """The robot, as far as it can be trusted, when the file as a whole did not validate.

    If only the robot's name or gain limits are broken, its joints are still good enough to
    check the controllers against (a broken gain limit is then not enforced, rather than
    replaced by a guess).
    """
    raw = data.get("robot")
    try:
        return RobotSpec.model_validate(raw, context={DEFER_CHECKS: True})
    except ValidationError:
        pass
    if not isinstance(raw, dict):
        return None
    try:
        joints = TypeAdapter(list[JointSpec]).validate_python(raw.get("joints"))
    except ValidationError:
        return None
    if not joints:
        return None

    def limit(key: str) -> float:
        value = raw.get(key, RobotSpec.model_fields[key].default)
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        return float(value) if ok and math.isfinite(value) and value > 0 else math.inf

    name = raw.get("name")
    return RobotSpec.model_construct(
        name=name if isinstance(name, str) and name else "(unnamed)",
        joints=joints,
        stiffness_limit=limit("stiffness_limit"),
        damping_limit=limit("damping_limit"),
    )


def _check_ros2_file(
    data: Any, positions: Positions, checker: Checker, registry: ControllerRegistry
) -> None:
    out = Positions(positions.file)
    imported = import_ros2_parameters(data, positions, out, CM_PATH)
    checker.problems += imported.problems
    if not imported.section:
        return
    cm_key = next((k for k in data if node_name(k) == "controller_manager"), None)
    if cm_key is not None:  # the manager itself, for its problems
        out.graft(positions, (cm_key, ROS_KEY), CM_PATH)
    checker.positions = out
    section = imported.section
    try:
        cm = ControllerManagerSpec.model_validate(section)
    except ValidationError as exc:
        checker.problems += validation_problems(exc, section, out, CM_PATH, ControllerManagerSpec)
        cm = lenient_controller_manager(section)
    controllers = {
        k: v for k, v in section.get("controllers", {}).items() if k not in imported.unchecked
    }
    params = check_controller_params(checker, controllers, registry, None)
    check_controller_manager(checker, cm, params, registry, None)


def load_config(path: str | Path, registry: ControllerRegistry | None = None) -> LoadedConfig:
    """Load a robot file or raise :class:`ConfigError` listing every problem."""
    loaded, problems = check_file(path, registry)
    if loaded is None:
        raise ConfigError(problems or [])
    return loaded
