"""Checks past the schema: controllers against their types, the robot and each other.

Every check adds :class:`~bar.errors.Problem` s and carries on, so one run of
``bar validate`` reports everything it can find.
"""

from __future__ import annotations

import math
from typing import Any

from pydantic import ValidationError

from bar.config.robot import ControllerManagerSpec, ControllerSpec, RobotSpec
from bar.control import ControllerContext, ControllerRegistry, UnknownControllerType
from bar.control.interfaces import split_interface_name
from bar.control.switching import rate_divisor
from bar.controllers.params import DEFER_CHECKS, ControllerParams
from bar.errors import Problem
from bar.files.pydantic_errors import validation_problems
from bar.files.yaml_source import KeyPath, Positions, format_path
from bar.suggest import did_you_mean
from bar.transport import Bus

CM_PATH: KeyPath = ("controller_manager",)
DEFAULT_STARTUP = "zero_torque_controller"


class Checker:
    """Collects problems, each located in the file by its key path."""

    def __init__(self, positions: Positions) -> None:
        self.positions = positions
        self.problems: list[Problem] = []

    def add(self, path: KeyPath, message: str) -> None:
        """Record a problem at ``path`` (named as written in the file it points into)."""
        self.problems.append(
            Problem(self.positions.lookup(path), format_path(self.positions.written(path)), message)
        )


def check_robot_joints(checker: Checker, raw_robot: Any) -> None:
    """Every joint name appears once; a repeat is reported where it is written again."""
    joints = raw_robot.get("joints") if isinstance(raw_robot, dict) else None
    if not isinstance(joints, list):
        return
    first: dict[str, int] = {}
    for i, joint in enumerate(joints):
        name = joint.get("name") if isinstance(joint, dict) else None
        if not isinstance(name, str):
            continue
        if name in first:
            where = checker.positions.lookup(("robot", "joints", first[name], "name"))
            checker.add(
                ("robot", "joints", i, "name"),
                f"joint {name!r} is listed twice (first as robot.joints[{first[name]}], "
                f"line {where.line})",
            )
        else:
            first[name] = i


def check_controller_params(
    checker: Checker,
    raw_controllers: dict[str, Any],
    registry: ControllerRegistry,
    robot: RobotSpec | None,
) -> dict[str, ControllerParams]:
    """Validate every controller's ``params`` against its type; return the valid ones."""
    out: dict[str, ControllerParams] = {}
    for name, raw in raw_controllers.items():
        if not isinstance(raw, dict) or not isinstance(raw.get("type"), str):
            continue  # the schema check already reported it
        base: KeyPath = (*CM_PATH, "controllers", name)
        try:
            cls = registry.resolve(raw["type"])
        except UnknownControllerType as exc:
            checker.add((*base, "type"), str(exc))
            continue
        params_cls = cls.Params
        raw_params = raw.get("params", {})
        if not isinstance(raw_params, dict):
            continue  # the schema check already reported it
        try:
            params = params_cls.model_validate(raw_params, context={DEFER_CHECKS: True})
        except ValidationError as exc:
            remap = getattr(params_cls, "source_path", None)
            checker.problems += validation_problems(
                exc, raw_params, checker.positions, (*base, "params"), params_cls, remap
            )
            continue
        assert isinstance(params, ControllerParams)
        for key, message in params.issues():
            checker.add((*base, "params", key), message)
        if robot is not None:
            _check_against_robot(checker, (*base, "params"), params, robot)
            if not _check_claims(checker, base, name, cls, params, robot):
                continue
        out[name] = params
    return out


def _check_against_robot(
    checker: Checker, base: KeyPath, params: ControllerParams, robot: RobotSpec
) -> None:
    joints = {j.name: j for j in robot.joints}
    limits = {lim.name: lim for lim in robot.joint_limits()}
    names = robot.joint_names
    for i, joint in enumerate(params.joints):
        if joint not in joints:
            checker.add(
                (*base, "joints", i),
                f"joint {joint!r} is not a joint of robot {robot.name}{did_you_mean(joint, names)}",
            )
    n = len(params.joints)
    for key, values in params.poses().items():
        if len(values) != n:
            continue  # already reported as a length mismatch
        for i, (joint, value) in enumerate(zip(params.joints, values, strict=True)):
            spec = joints.get(joint)
            if spec is None:
                continue
            lower, upper = spec.position_limits
            if not lower <= value <= upper:
                checker.add(
                    (*base, key, i),
                    f"{key}[{i}] = {value} rad for {joint} is outside its position limits "
                    f"[{lower}, {upper}]",
                )
    for kind, keys in (("stiffness", params.stiffness_fields), ("damping", params.damping_fields)):
        for key in keys:
            values = params.vectors().get(key) or []
            if len(values) != n:
                continue
            for i, (joint, value) in enumerate(zip(params.joints, values, strict=True)):
                lim = limits.get(joint)
                if lim is None:
                    continue
                top = lim.stiffness_max if kind == "stiffness" else lim.damping_max
                if value > top:
                    checker.add(
                        (*base, key, i),
                        f"{key}[{i}] = {value} for {joint} exceeds its {kind} limit {top}",
                    )


def _check_claims(
    checker: Checker,
    base: KeyPath,
    name: str,
    cls: type,
    params: ControllerParams,
    robot: RobotSpec,
) -> bool:
    """Whether the controller can be created and claims only joints of the robot.

    Joints listed in ``params.joints`` were already checked; this catches a controller that
    claims others (a broadcaster, say, or a third-party type with its own naming).
    """
    # Instantiating is side-effect free (subscriptions happen in on_configure): it asks the
    # controller itself which interfaces it will claim.
    context = ControllerContext(name, Bus(), lambda: 0.0, 500.0, tuple(robot.joint_names))
    try:
        controller = cls(params, context)
        claimed = controller.command_interface_configuration()
        read = controller.state_interface_configuration()
    except Exception as exc:
        checker.add(base, f"controller {name} could not be created: {exc}")
        return False
    known = set(robot.joint_names)
    for iface in [*claimed, *read]:
        joint, _ = split_interface_name(iface)
        if joint in params.joints:
            continue  # reported by _check_against_robot, at its line
        if joint not in known:
            checker.add(base, f"claims {iface}, but {joint!r} is not a joint of the robot")
            return False
    return True


def claims_commands(
    raw_controllers: dict[str, Any], params: dict[str, ControllerParams], name: str,
    registry: ControllerRegistry, robot: RobotSpec,
) -> bool:
    """Whether controller ``name`` claims command interfaces (is a *mode* controller)."""
    cls = registry.resolve(raw_controllers[name]["type"])
    context = ControllerContext(name, Bus(), lambda: 0.0, 500.0, tuple(robot.joint_names))
    return bool(cls(params[name], context).command_interface_configuration())


def lenient_controller_manager(raw: Any) -> ControllerManagerSpec:
    """The parts of an unvalidated ``controller_manager`` mapping that make sense.

    Used when the schema check failed somewhere, so the fallback and startup checks still
    run on what is there (the schema errors themselves are already reported).
    """
    raw = raw if isinstance(raw, dict) else {}
    entries = raw.get("controllers")
    controllers: dict[str, ControllerSpec] = {}
    for name, entry in (entries if isinstance(entries, dict) else {}).items():
        entry = entry if isinstance(entry, dict) else {}
        fallbacks = entry.get("fallback_controllers")
        controllers[name] = ControllerSpec.model_construct(
            type=entry.get("type") if isinstance(entry.get("type"), str) else "",
            params={},
            fallback_controllers=[f for f in fallbacks if isinstance(f, str)]
            if isinstance(fallbacks, list)
            else [],
            update_rate=_rate_or_zero(entry.get("update_rate")),
        )
    startup = raw.get("startup_controllers")
    if startup is not None:
        startup = [s for s in startup if isinstance(s, str)] if isinstance(startup, list) else []
    manager_rate = _rate_or_zero(raw.get("update_rate", 500.0))
    if not manager_rate:
        # The manager's own rate is broken (the schema says so): rates cannot be judged.
        for spec in controllers.values():
            spec.update_rate = 0.0
    return ControllerManagerSpec.model_construct(
        controllers=controllers, startup_controllers=startup, update_rate=manager_rate or 500.0
    )


def _rate_or_zero(value: Any) -> float:
    """A usable rate from an unvalidated value (0: none, or not a number the schema accepts)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return 0.0
    rate = float(value)
    return rate if math.isfinite(rate) and rate > 0 else 0.0


def check_update_rates(checker: Checker, cm: ControllerManagerSpec) -> None:
    """Every controller's update_rate divides the manager's (it runs every k-th cycle)."""
    for name, spec in cm.controllers.items():
        try:
            rate_divisor(cm.update_rate, spec.update_rate)
        except ValueError as exc:
            checker.add((*CM_PATH, "controllers", name, "update_rate"), str(exc))


def check_controller_manager(
    checker: Checker,
    cm: ControllerManagerSpec,
    params: dict[str, ControllerParams],
    registry: ControllerRegistry,
    robot: RobotSpec | None,
) -> None:
    """Fallbacks and startup controllers exist; the startup set is soft and unambiguous.

    Soft means what each type declares (:meth:`ControllerRegistry.kind`); an unknown type
    counts as stiff.
    """
    check_update_rates(checker, cm)
    names = list(cm.controllers)
    for name, spec in cm.controllers.items():
        for i, fb in enumerate(spec.fallback_controllers):
            path = (*CM_PATH, "controllers", name, "fallback_controllers", i)
            if fb == name:
                checker.add(path, f"{name} lists itself as a fallback controller")
            elif fb not in cm.controllers:
                checker.add(path, f"fallback controller {fb!r} is not defined"
                                  f"{did_you_mean(fb, names)}")
    startup = startup_controllers(cm, params, registry, robot)
    if cm.startup_controllers is None:
        if DEFAULT_STARTUP not in cm.controllers:
            checker.add(
                (*CM_PATH, "controllers"),
                f"no {DEFAULT_STARTUP} is defined: the robot needs a soft controller active at "
                "start (or list one in startup_controllers)",
            )
        elif cm.controllers[DEFAULT_STARTUP].type and (
            kind := registry.kind_or_stiff(cm.controllers[DEFAULT_STARTUP].type)
        ).is_stiff:
            checker.add(
                (*CM_PATH, "controllers", DEFAULT_STARTUP, "type"),
                f"{DEFAULT_STARTUP} is activated at start, but its type "
                f"{cm.controllers[DEFAULT_STARTUP].type} is a {kind.value} controller: the "
                "robot would be stiff from the first tick",
            )
        return
    for i, name in enumerate(cm.startup_controllers):
        if name not in cm.controllers:
            checker.add(
                (*CM_PATH, "startup_controllers", i),
                f"startup controller {name!r} is not defined{did_you_mean(name, names)}",
            )
        elif cm.controllers[name].type and (
            kind := registry.kind_or_stiff(cm.controllers[name].type)
        ).is_stiff:
            checker.add(
                (*CM_PATH, "startup_controllers", i),
                f"startup controller {name} is a {kind.value} controller "
                f"({cm.controllers[name].type}): the robot would be stiff from the first tick, "
                "before the mode manager runs; start soft (zero torque or damping)",
            )
    if robot is None:
        return
    raw = {n: {"type": s.type} for n, s in cm.controllers.items()}
    modes = [n for n in startup if n in params and claims_commands(raw, params, n, registry, robot)]
    if len(modes) > 1:
        checker.add(
            (*CM_PATH, "startup_controllers"),
            f"more than one controller claiming commands at startup: {modes}",
        )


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
