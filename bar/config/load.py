"""Load a robot file, top to bottom, one stage per module:

1. **read** — YAML with the position of every key (:mod:`bar.files.yaml_source`);
2. **import** — the ROS 2 parameter file it names, merged in (:mod:`bar.config.ros2_merge`);
3. **schema** — the file's shape, each controller's params against its type
   (:mod:`bar.config.schema`);
4. **cross-checks** — every check registered with ``@check`` (:mod:`bar.config.checks`);
5. **build** — a :class:`LoadedConfig` (:mod:`bar.config.build`).

Every stage adds located problems and hands on what makes sense, so one run reports
everything. :func:`check_file` returns every problem found; :func:`load_config` raises them
all as one :class:`~bar.errors.ConfigError`. A ROS 2 parameter file of controllers can be
checked on its own too (without a robot, so joint names and limits are not checked).
:func:`check_loaded` runs the checks that open the files a loaded robot file names
(``bar validate`` runs it; a plain load does not).
"""

from __future__ import annotations

from collections.abc import Collection
from pathlib import Path
from typing import Any

import bar.config.checks  # noqa: F401  (registers bar's checks)
from bar.config.build import LoadedConfig, build
from bar.config.check_registry import CheckContext, Checker, Phase, run_checks
from bar.config.robot import ControllerManagerSpec
from bar.config.ros2_merge import import_ros2_file, merge_ros2_parameters
from bar.config.ros2_params import is_ros2_parameter_file
from bar.config.schema import (
    EXPECTED_LAYOUT,
    controller_params,
    lenient_controller_manager,
    trusted_robot,
    validate_controller_manager,
    validate_schema,
    what_is,
)
from bar.control import ControllerRegistry
from bar.controllers import default_registry
from bar.errors import ConfigError, Problem
from bar.files.yaml_source import Positions, load_yaml

__all__ = ["LoadedConfig", "check_file", "check_loaded", "in_reading_order", "load_config"]


def check_file(
    path: str | Path, registry: ControllerRegistry | None = None
) -> tuple[LoadedConfig | None, list[Problem]]:
    """Check a robot file (or a ROS 2 parameter file); return it if valid, and all problems.

    Problems come in reading order: those of ``path`` by line and column, then those of the
    ROS 2 parameter file it names.
    """
    path = Path(path)
    loaded, problems = _load(path, registry or default_registry())
    return loaded, in_reading_order(problems, str(path))


def _load(path: Path, registry: ControllerRegistry) -> tuple[LoadedConfig | None, list[Problem]]:
    # 1. read
    try:
        data, positions = load_yaml(path)
    except ConfigError as exc:
        return None, exc.problems
    checker = Checker(positions)
    if is_ros2_parameter_file(data):
        _check_ros2_file(data, positions, checker, registry)
        return None, checker.problems
    if not isinstance(data, dict):
        checker.add((), f"{what_is(data)}; {EXPECTED_LAYOUT}")
        return None, checker.problems
    # 2. import the ROS 2 parameter file it names
    merged = merge_ros2_parameters(path, data, checker)
    # 3. schema
    config = validate_schema(data, checker)
    robot = trusted_robot(data, config)
    cm_raw = data.get("controller_manager")
    raw_controllers = cm_raw.get("controllers") if isinstance(cm_raw, dict) else None
    if not isinstance(raw_controllers, dict):
        raw_controllers = {}
    validated, usable = controller_params(
        checker, {k: v for k, v in raw_controllers.items() if k not in merged.unchecked},
        registry, robot,
    )
    cm: ControllerManagerSpec | None = None
    if merged.controllers_known and isinstance(cm_raw, dict):
        cm = config.controller_manager if config else lenient_controller_manager(cm_raw)
    # 4. cross-checks
    run_checks(Phase.FILE, CheckContext(checker, registry, data, config, robot, cm, usable,
                                        validated))
    if config is None or cm is None or checker.problems:
        return None, checker.problems
    # 5. build
    return build(path, config, usable, registry, positions, data), []


def _check_ros2_file(
    data: Any, positions: Positions, checker: Checker, registry: ControllerRegistry
) -> None:
    """A ROS 2 parameter file on its own: stages 2-4 without a robot."""
    section, unchecked = import_ros2_file(data, positions, checker)
    if section is None:
        return
    cm = validate_controller_manager(section, checker)
    controllers = {k: v for k, v in section.get("controllers", {}).items() if k not in unchecked}
    validated, usable = controller_params(checker, controllers, registry, None)
    run_checks(Phase.FILE, CheckContext(checker, registry, {}, None, None, cm, usable, validated))


def check_loaded(loaded: LoadedConfig, registry: ControllerRegistry | None = None,
                 *, open_files: bool = True, skip: Collection[str] = ()) -> list[Problem]:
    """The problems of a loaded robot file found by the checks that need it whole.

    ``open_files=False`` skips those that open the files it names (model, policies);
    ``skip`` names checks to leave out (:func:`~bar.config.check_registry.run_checks`).
    """
    checker = Checker(loaded.positions)
    run_checks(Phase.LOADED, CheckContext(
        checker, registry or default_registry(), loaded.raw, loaded.config, loaded.robot,
        loaded.config.controller_manager, loaded.params, loaded.params, loaded),
        open_files=open_files, skip=skip)
    return checker.problems


def in_reading_order(problems: list[Problem], first_file: str) -> list[Problem]:
    """``problems`` sorted by file (``first_file`` first), line and column; stable otherwise."""

    def key(p: Problem) -> tuple[bool, bool, str, int, int]:
        loc = p.location
        if loc is None:
            return (False, False, "", 0, 0)
        return (True, loc.file != first_file, loc.file, loc.line, loc.column)

    return sorted(problems, key=key)


def load_config(path: str | Path, registry: ControllerRegistry | None = None) -> LoadedConfig:
    """Load a robot file or raise :class:`ConfigError` listing every problem."""
    loaded, problems = check_file(path, registry)
    if loaded is None:
        raise ConfigError(problems or [])
    return loaded
