"""Import a ROS 2 parameter file of controllers, as ros2_control's spawner reads it.

Both layouts ros2_control ships are read, and may be mixed:

    controller_manager:            # the manager declares each controller's type …
      ros__parameters:
        update_rate: 500
        standby_controller:
          type: bar/StandbyController
          fallback_controllers: [damping_controller]
    standby_controller:
      ros__parameters:
        update_rate: 250           # optional; a divisor of the manager's rate
        joints: [...]

    damping_controller:            # … or the controller declares its own (the per-controller
      ros__parameters:             # layout of current ros2_control_demos, Jazzy and later)
        type: bar/DampingController
        fallback_controllers: [zero_torque_controller]
        joints: [...]

Node keys may carry a namespace — ``/controller_manager``, ``/rrbot/controller_manager``,
``/**/controller_manager`` — and ``/**:`` holds parameters for every node. A node given
under several keys (``/**/x`` and ``/rrbot/x``) gets their parameters merged in file order,
later keys winning, as ROS 2 applies them. What bar does not read is said as such: a file
for several namespaces (several robots), parameters under ``/**:`` other than
``use_sim_time`` (which bar ignores everywhere: its own clock decides), a ROS 2 file with
no controller manager and no controller type.

The result is bar's ``controller_manager`` section, with every position kept so errors
point into the ROS file and name its keys.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from bar.errors import Problem
from bar.files.yaml_source import KeyPath, Positions, format_path
from bar.suggest import closest

ROS_KEY = "ros__parameters"
CM_NODE = "controller_manager"
CM_ENTRY_KEYS = ("type", "fallback_controllers")
RATE_KEY = "update_rate"
"""A controller's own parameter that the manager, not the controller, reads."""
WILDCARD = "/**"
EVERY_NODE = ("*", "**")
IGNORED = ("use_sim_time",)
"""Standard node parameters bar accepts and ignores (its clock is the stack's)."""
NOT_ROS2 = "not a ROS 2 parameter file: expected controller_manager: ros__parameters:"


class Ros2Import(NamedTuple):
    """What :func:`import_ros2_parameters` found."""

    section: dict[str, Any]
    """bar's ``controller_manager`` section: update_rate, controllers with type and params."""
    problems: list[Problem]
    """Everything wrong with the file's layout, located in the ROS file."""
    unchecked: set[str]
    """Controllers whose parameter section is malformed: their params are not checked."""


def split_key(key: str) -> tuple[str, str]:
    """``/rrbot/controller_manager`` → (``rrbot``, ``controller_manager``); ``/**`` → ("", "**")."""
    parts = key.strip().strip("/").split("/")
    return "/".join(parts[:-1]), parts[-1]


def node_name(key: str) -> str:
    """The node a top-level key is for: ``/ns/controller_manager`` → ``controller_manager``.

    ``/**`` (every node) stays ``/**``.
    """
    _, name = split_key(key)
    return WILDCARD if name in EVERY_NODE else name


def is_ros2_parameter_file(data: Any) -> bool:
    """Whether ``data`` is a ROS 2 parameter file: a node key holding ``ros__parameters``."""
    if not isinstance(data, dict):
        return False
    return any(isinstance(v, dict) and ROS_KEY in v for v in data.values())


class _Merged(NamedTuple):
    params: dict[str, Any]
    origin: dict[str, str]
    """Parameter → the top-level key whose value is kept (the last one giving it)."""
    ok: bool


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
        problem((), NOT_ROS2)
        return Ros2Import({}, problems, unchecked)
    groups: dict[str, list[str]] = {}
    every: list[str] = []
    namespaces: dict[str, str] = {}
    for key in data:
        namespace, name = split_key(str(key))
        if name in EVERY_NODE and not namespace:
            every.append(key)
            continue
        if namespace and "*" not in namespace:
            namespaces.setdefault(namespace, key)
        groups.setdefault(name, []).append(key)
    if len(namespaces) > 1:
        first, second = list(namespaces.items())[:2]
        problem((second[1],), (
            f"a ROS 2 parameter file for several namespaces (/{first[0]}, /{second[0]}, …), "
            "i.e. several robots; bar runs one robot per file: keep one namespace (or /**/) "
            "in this file and give the other robots files of their own"))
        return Ros2Import({}, problems, unchecked)

    def merged(keys: list[str]) -> _Merged:
        params: dict[str, Any] = {}
        origin: dict[str, str] = {}
        ok = True
        for key in keys:
            value = data[key]
            if not isinstance(value, dict) or ROS_KEY not in value:
                problem((key,), f"{key} must hold a {ROS_KEY}: mapping of parameters")
                ok = False
                continue
            for k in value:
                if k != ROS_KEY:
                    problem((key, k), f"unknown key {k!r}; {node_name(key)}'s parameters go "
                                      f"under {ROS_KEY}:")
            own = value[ROS_KEY]
            if own is None:
                continue
            if not isinstance(own, dict):
                problem((key, ROS_KEY), "must be a mapping of parameters")
                ok = False
                continue
            for k, v in own.items():
                if k in IGNORED:
                    continue
                params[k] = v
                origin[k] = key
        return _Merged(params, origin, ok)

    for_all = merged(every)
    for k, key in for_all.origin.items():
        problem((key, ROS_KEY, k), (
            f"bar applies no parameter to every node ({key}: sets {k!r}); only "
            f"{', '.join(IGNORED)} may be given there (and is ignored: bar's clock decides). "
            f"Give {k} under the node it is for"))

    cm_keys = groups.pop(CM_NODE, [])
    section: dict[str, Any] = {"controllers": {}}
    cm = merged(cm_keys) if cm_keys else _Merged({}, {}, True)
    if cm_keys:
        # Problems with the set of controllers ("no zero_torque_controller") point at the
        # manager's parameters.
        out_positions.graft(positions, (cm_keys[0], ROS_KEY), (*target, "controllers"))
    else:
        out_positions.set((*target, "controllers"), positions.lookup(()))
    if not cm.ok:
        return Ros2Import({}, problems, unchecked)
    declared: dict[str, dict[str, Any]] = {}
    for key, value in cm.params.items():
        cm_path: KeyPath = (cm.origin[key], ROS_KEY)
        if not _is_controller_entry(key, value, groups):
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
        declared[key] = entry
    for name, keys in groups.items():
        own = merged(keys)
        if name not in declared and not ("type" in own.params and own.ok):
            if own.ok:
                problem((keys[0],), (
                    f"parameters for {keys[0]!r}, which the controller_manager does not load "
                    f"(declare it under controller_manager: {ROS_KEY}: with a type, or give "
                    f"it a type under its own {ROS_KEY}:)"))
            continue
        entry = declared.setdefault(name, {})
        if not own.ok:
            entry["params"] = {}
            unchecked.add(name)
            continue
        params = dict(own.params)
        for k, key in own.origin.items():
            out_positions.graft(positions, (key, ROS_KEY, k),
                                (*target, "controllers", name, "params", k))
        out_positions.graft(positions, (keys[-1], ROS_KEY),
                            (*target, "controllers", name, "params"))
        for k in (*CM_ENTRY_KEYS, RATE_KEY):
            if k not in params:
                continue
            # ros2_control reads these from the controller's own parameters too; bar keeps
            # them beside type and fallbacks, where the manager reads them.
            value = params.pop(k)
            where = (own.origin[k], ROS_KEY, k)
            if k in entry and k != RATE_KEY and entry[k] != value:
                problem(where, (f"{k} {value!r} here, but controller_manager: {ROS_KEY}: "
                                f"declares {name}'s {k} as {entry[k]!r}"))
                continue
            entry[k] = value
            out_positions.graft(positions, where, (*target, "controllers", name, k))
        entry["params"] = params
    for name, entry in declared.items():
        entry.setdefault("params", {})
        section["controllers"][name] = entry
    return Ros2Import(section, problems, unchecked)


def _is_controller_entry(key: str, value: Any, nodes: dict[str, list[str]]) -> bool:
    """A mapping under the manager's parameters that declares a controller (maybe badly)."""
    if not isinstance(value, dict):
        return False
    return "type" in value or "fallback_controllers" in value or key in nodes
