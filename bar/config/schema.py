"""Stage 3 of a load: the file against its schema, and each controller against its type.

:func:`validate_schema` checks the shape of the whole file (:class:`RobotConfig`, with
checks that need positions deferred to the cross-checks); :func:`controller_params`
resolves each controller's type, validates its ``params`` against that type's model and
creates it once, to ask which interfaces it claims. When part of the file is broken, the
parts that make sense are still handed on (:func:`trusted_robot`,
:func:`lenient_controller_manager`), so the cross-checks report everything in one run.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from pydantic import TypeAdapter, ValidationError

from bar.config.check_registry import CM_PATH, Checker
from bar.config.robot import (
    ControllerManagerSpec,
    ControllerSpec,
    JointSpec,
    RobotConfig,
    RobotSpec,
)
from bar.control import ControllerContext, ControllerRegistry, UnknownControllerType
from bar.control.interfaces import split_interface_name
from bar.controllers.params import DEFER_CHECKS, ControllerParams
from bar.files.pydantic_errors import validation_problems
from bar.files.yaml_source import KeyPath
from bar.transport import Bus

EXPECTED_LAYOUT = "a robot file is a mapping with robot:, hardware: and controller_manager:"


def what_is(data: Any) -> str:
    """What a file that is not a mapping holds, for the message that says so."""
    if data is None:
        return "the file is empty"
    if isinstance(data, list):
        return "the file holds a list"
    return f"the file holds a single value ({data!r})"


def validate_schema(data: dict[str, Any], checker: Checker) -> RobotConfig | None:
    """The whole file as a :class:`RobotConfig`, or None with its problems added."""
    try:
        return RobotConfig.model_validate(data, context={DEFER_CHECKS: True})
    except ValidationError as exc:
        checker.problems += validation_problems(
            exc, data, checker.positions, (), RobotConfig, _dotted_keys_as_written(data)
        )
        return None


def _dotted_keys_as_written(data: dict[str, Any]) -> Callable[[KeyPath], KeyPath]:
    """Map an error in ``mode_manager.joy.X`` back to ``joy.X`` when the file wrote it dotted.

    The mode manager takes the seed's dotted ROS names (``joy.lost_timeout_s: 0.5``) as well
    as the nested form; without this an error in a dotted key would point at its section.
    """
    section = data.get("mode_manager")
    dotted = {k for k in section if isinstance(k, str) and "." in k} if isinstance(
        section, dict) else set()

    def remap(loc: KeyPath) -> KeyPath:
        if len(loc) >= 3 and loc[0] == "mode_manager" and f"{loc[1]}.{loc[2]}" in dotted:
            return ("mode_manager", f"{loc[1]}.{loc[2]}", *loc[3:])
        return loc

    return remap


def trusted_robot(data: dict[str, Any], config: RobotConfig | None) -> RobotSpec | None:
    """The robot, as far as it can be trusted, when the file as a whole did not validate.

    If only the robot's name or gain limits are broken, its joints are still good enough to
    check the controllers against (a broken gain limit is then not enforced, rather than
    replaced by a guess).
    """
    if config is not None:
        return config.robot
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


def controller_params(
    checker: Checker,
    raw_controllers: dict[str, Any],
    registry: ControllerRegistry,
    robot: RobotSpec | None,
) -> tuple[dict[str, ControllerParams], dict[str, ControllerParams]]:
    """(params that validated, those whose controller can also be created on ``robot``).

    Each controller's ``params`` are validated against its type's model; with a robot, the
    controller is created once to ask which interfaces it claims, and one that cannot be
    created or claims joints the robot lacks is left out of the second mapping (the checks
    that create controllers skip it).
    """
    validated: dict[str, ControllerParams] = {}
    usable: dict[str, ControllerParams] = {}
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
        validated[name] = params
        if robot is None or _can_be_created(checker, base, name, cls, params, robot):
            usable[name] = params
    return validated, usable


def _can_be_created(
    checker: Checker,
    base: KeyPath,
    name: str,
    cls: type,
    params: ControllerParams,
    robot: RobotSpec,
) -> bool:
    """Whether the controller can be created and claims only joints of the robot.

    Joints listed in ``params.joints`` are checked by the ``controllers.robot`` check; this
    catches a controller that claims others (a broadcaster, say, or a third-party type with
    its own naming).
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
            continue  # reported by the controllers.robot check, at its line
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


def validate_controller_manager(section: dict[str, Any], checker: Checker) -> ControllerManagerSpec:
    """A ROS 2 file's manager section on its own (validated, else its legible parts)."""
    try:
        return ControllerManagerSpec.model_validate(section)
    except ValidationError as exc:
        checker.problems += validation_problems(
            exc, section, checker.positions, CM_PATH, ControllerManagerSpec)
        return lenient_controller_manager(section)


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
