"""Import a ROS 2 parameter file of controllers, as ros2_control's spawner reads it.

    controller_manager:
      ros__parameters:
        update_rate: 500
        standby_controller:
          type: bar/StandbyController
          fallback_controllers: [damping_controller]
    standby_controller:
      ros__parameters:
        update_rate: 250     # optional; a divisor of the manager's rate
        joints: [...]

becomes bar's ``controller_manager`` section, with every position kept so errors point
into the ROS file.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from bar.errors import Problem
from bar.files.yaml_source import KeyPath, Positions, format_path
from bar.suggest import closest

ROS_KEY = "ros__parameters"
CM_ENTRY_KEYS = ("type", "fallback_controllers")
RATE_KEY = "update_rate"
"""A controller's own parameter that the manager, not the controller, reads."""
WILDCARD = "/**"


class Ros2Import(NamedTuple):
    """What :func:`import_ros2_parameters` found."""

    section: dict[str, Any]
    """bar's ``controller_manager`` section: update_rate, controllers with type and params."""
    problems: list[Problem]
    """Everything wrong with the file's layout, located in the ROS file."""
    unchecked: set[str]
    """Controllers whose parameter section is malformed: their params are not checked."""


def node_name(key: str) -> str:
    """``/controller_manager`` and ``controller_manager`` name the same node."""
    return key[1:] if key.startswith("/") and key != WILDCARD else key


def is_ros2_parameter_file(data: Any) -> bool:
    """Whether ``data`` looks like a ROS 2 parameter file with a controller manager."""
    if not isinstance(data, dict):
        return False
    cm = next((v for k, v in data.items() if node_name(k) == "controller_manager"), None)
    return isinstance(cm, dict) and ROS_KEY in cm


def _is_controller_entry(key: str, value: Any, data: dict[str, Any]) -> bool:
    """A mapping under the manager's parameters that declares a controller (maybe badly)."""
    if not isinstance(value, dict):
        return False
    return "type" in value or "fallback_controllers" in value or key in data


def import_ros2_parameters(
    data: Any, positions: Positions, out_positions: Positions, target: KeyPath
) -> Ros2Import:
    """The ``controller_manager`` section equivalent to a ROS 2 parameter file.

    Positions of the ROS file are grafted into ``out_positions`` under ``target`` (the path
    of the controller_manager section in the robot config), with the keys as the ROS file
    spells them, so every later problem points into the ROS file and names its keys.
    """
    problems: list[Problem] = []
    unchecked: set[str] = set()

    def problem(path: KeyPath, message: str) -> None:
        problems.append(Problem(positions.lookup(path), format_path(path), message))

    if not is_ros2_parameter_file(data):
        problem((), "not a ROS 2 parameter file: expected controller_manager: ros__parameters:")
        return Ros2Import({}, problems, unchecked)
    nodes = {node_name(k): k for k in data}
    cm_key = nodes["controller_manager"]
    cm_path: KeyPath = (cm_key, ROS_KEY)
    cm_params = data[cm_key][ROS_KEY]
    section: dict[str, Any] = {"controllers": {}}
    # Problems with the set of controllers ("no zero_torque_controller") point at the
    # manager's parameters.
    out_positions.graft(positions, cm_path, (*target, "controllers"))
    if cm_params is None:
        return Ros2Import(section, problems, unchecked)
    if not isinstance(cm_params, dict):
        problem(cm_path, "must be a mapping of parameters")
        return Ros2Import({}, problems, unchecked)
    for key, value in cm_params.items():
        if not _is_controller_entry(key, value, nodes):
            section[key] = value
            out_positions.graft(positions, (*cm_path, key), (*target, key))
            continue
        entry: dict[str, Any] = {}
        for k, v in value.items():
            if k not in CM_ENTRY_KEYS:
                close = closest(k, CM_ENTRY_KEYS)
                hint = f"did you mean {close!r}? " if close else ""
                problem(
                    (*cm_path, key, k),
                    f"unknown key {k!r}; {hint}a controller entry takes only type and "
                    f"fallback_controllers (its parameters go under {key}: {ROS_KEY}:)",
                )
                continue
            entry[k] = v
        out_positions.graft(positions, (*cm_path, key), (*target, "controllers", key))
        own_key = nodes.get(key)
        own = data.get(own_key) if own_key is not None else None
        if own_key is None:
            entry["params"] = {}
        elif isinstance(own, dict) and ROS_KEY in own:
            params = own[ROS_KEY]
            entry["params"] = {} if params is None else params
            out_positions.graft(
                positions, (own_key, ROS_KEY), (*target, "controllers", key, "params")
            )
            if isinstance(params, dict) and RATE_KEY in params:
                # ros2_control reads a controller's rate from its own parameters; bar keeps
                # it beside type and fallbacks, where the manager reads it.
                entry["params"] = {k: v for k, v in params.items() if k != RATE_KEY}
                entry[RATE_KEY] = params[RATE_KEY]
                out_positions.graft(
                    positions, (own_key, ROS_KEY, RATE_KEY),
                    (*target, "controllers", key, RATE_KEY),
                )
            extra = [k for k in own if k != ROS_KEY]
            for k in extra:
                problem((own_key, k), f"unknown key {k!r}; {key}'s parameters go under {ROS_KEY}:")
        else:
            problem((own_key,), f"{own_key} must hold a {ROS_KEY}: mapping of parameters")
            unchecked.add(key)
        section["controllers"][key] = entry
    known = set(section["controllers"]) | {"controller_manager", WILDCARD}
    for key in data:
        if node_name(key) not in known:
            problem(
                (key,),
                f"parameters for {key!r}, which the controller_manager does not load "
                f"(declare it under controller_manager: {ROS_KEY}: with a type)",
            )
    return Ros2Import(section, problems, unchecked)
