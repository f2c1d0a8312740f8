"""Import a ROS 2 parameter file of controllers, as ros2_control's spawner reads it.

    controller_manager:
      ros__parameters:
        update_rate: 500
        standby_controller:
          type: bar/StandbyController
          fallback_controllers: [damping_controller]
    standby_controller:
      ros__parameters:
        joints: [...]

becomes bar's ``controller_manager`` section, with every position kept so errors point
into the ROS file.
"""

from __future__ import annotations

from typing import Any

from bar.config.yaml_source import Positions, format_path
from bar.errors import Problem

ROS_KEY = "ros__parameters"
CM_ENTRY_KEYS = ("type", "fallback_controllers")


def is_ros2_parameter_file(data: Any) -> bool:
    """Whether ``data`` looks like a ROS 2 parameter file with a controller manager."""
    return (
        isinstance(data, dict)
        and isinstance(data.get("controller_manager"), dict)
        and ROS_KEY in data["controller_manager"]
    )


def import_ros2_parameters(
    data: Any, positions: Positions, out_positions: Positions, target: tuple[str, ...]
) -> tuple[dict[str, Any], list[Problem]]:
    """The ``controller_manager`` section equivalent to a ROS 2 parameter file.

    Positions of the ROS file are grafted into ``out_positions`` under ``target`` (the path
    of the controller_manager section in the robot config).
    """
    problems: list[Problem] = []

    def problem(path: tuple[str | int, ...], message: str) -> None:
        problems.append(Problem(positions.lookup(path), format_path(path), message))

    if not is_ros2_parameter_file(data):
        problem((), "not a ROS 2 parameter file: expected controller_manager: ros__parameters:")
        return {}, problems
    cm_params = data["controller_manager"][ROS_KEY] or {}
    if not isinstance(cm_params, dict):
        problem(("controller_manager", ROS_KEY), "must be a mapping")
        return {}, problems
    section: dict[str, Any] = {"controllers": {}}
    cm_path: tuple[str, ...] = ("controller_manager", ROS_KEY)
    for key, value in cm_params.items():
        if isinstance(value, dict) and "type" in value:
            entry: dict[str, Any] = {}
            for k, v in value.items():
                if k not in CM_ENTRY_KEYS:
                    problem((*cm_path, key, k), f"unknown key {k!r}; expected {CM_ENTRY_KEYS}")
                    continue
                entry[k] = v
            out_positions.graft(positions, (*cm_path, key), (*target, "controllers", key))
            own = data.get(key)
            if own is None:
                entry["params"] = {}
            elif isinstance(own, dict) and isinstance(own.get(ROS_KEY, {}), dict):
                entry["params"] = own.get(ROS_KEY) or {}
                out_positions.graft(
                    positions, (key, ROS_KEY), (*target, "controllers", key, "params")
                )
            else:
                problem((key,), f"{key} must hold a ros__parameters mapping")
            section["controllers"][key] = entry
        else:
            section[key] = value
            out_positions.graft(positions, (*cm_path, key), (*target, key))
    known = set(section["controllers"]) | {"controller_manager"}
    for key in data:
        if key not in known and key != "/**":
            problem((key,), f"parameters for {key!r}, which the controller_manager does not load")
    return section, problems
