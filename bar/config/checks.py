"""Stage 4 of a load: every check past the schema, each registered here with its name.

This module is the one home of the robot file's cross-checks (the statechart's are in
:mod:`bar.modes.checks`). To add one, write a function of a
:class:`~bar.config.check_registry.CheckContext` below and decorate it with
``@check("section.what")`` (``phase=Phase.LOADED`` if it opens files the robot file
names); it then runs in every load, in the order of this file. A check adds located
problems and carries on, so one run of ``bar validate`` reports everything it can find;
what it needs may be missing when part of the file did not validate (``ctx.robot``,
``ctx.cm`` are then None), and it returns early.

Knowledge a check needs from a package stays in that package (a controller's
``params.issues()``, a hardware spec's ``problems()``, :func:`bar.modes.joy.binding_problems`);
the check here says where in the file the problem is.
"""

from __future__ import annotations

from collections.abc import Collection
from typing import Any

from bar.config.bridge_checks import bridged_topic_problems
from bar.config.build import DEFAULT_STARTUP, startup_controllers
from bar.config.check_registry import CM_PATH, CheckContext, Checker, Phase, check
from bar.config.schema import claims_commands
from bar.control.switching import rate_divisor
from bar.files.yaml_source import KeyPath
from bar.hardware.mujoco_spec import MujocoHardwareSpec
from bar.modes.joy import binding_problems
from bar.suggest import did_you_mean

# ------------------------------------------------------------------ FILE: every load


@check("robot.joints.unique")
def check_robot_joints(ctx: CheckContext) -> None:
    """Every joint name appears once; a repeat is reported where it is written again."""
    raw_robot = ctx.data.get("robot")
    joints = raw_robot.get("joints") if isinstance(raw_robot, dict) else None
    if not isinstance(joints, list):
        return
    first: dict[str, int] = {}
    for i, joint in enumerate(joints):
        name = joint.get("name") if isinstance(joint, dict) else None
        if not isinstance(name, str):
            continue
        if name in first:
            where = ctx.checker.positions.lookup(("robot", "joints", first[name], "name"))
            ctx.checker.add(
                ("robot", "joints", i, "name"),
                f"joint {name!r} is listed twice (first as robot.joints[{first[name]}], "
                f"line {where.line})",
            )
        else:
            first[name] = i


def _params_path(name: str) -> KeyPath:
    return (*CM_PATH, "controllers", name, "params")


@check("controllers.params")
def check_params_issues(ctx: CheckContext) -> None:
    """Each controller's own rules on its params (``ControllerParams.issues``)."""
    for name, params in ctx.validated_params.items():
        for key, message in params.issues():
            ctx.checker.add((*_params_path(name), key), message)


@check("controllers.robot")
def check_params_against_robot(ctx: CheckContext) -> None:
    """A controller's joints are the robot's; its poses lie inside limits, its gains below."""
    robot = ctx.robot
    if robot is None:
        return
    joints = {j.name: j for j in robot.joints}
    limits = {lim.name: lim for lim in robot.joint_limits()}
    names = robot.joint_names
    for name, params in ctx.validated_params.items():
        base = _params_path(name)
        for i, joint in enumerate(params.joints):
            if joint not in joints:
                ctx.checker.add(
                    (*base, "joints", i),
                    f"joint {joint!r} is not a joint of robot {robot.name}"
                    f"{did_you_mean(joint, names)}",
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
                    ctx.checker.add(
                        (*base, key, i),
                        f"{key}[{i}] = {value} rad for {joint} is outside its position limits "
                        f"[{lower}, {upper}]",
                    )
        for kind, keys in (("stiffness", params.stiffness_fields),
                           ("damping", params.damping_fields)):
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
                        ctx.checker.add(
                            (*base, key, i),
                            f"{key}[{i}] = {value} for {joint} exceeds its {kind} limit {top}",
                        )


@check("controller_manager.update_rates")
def check_update_rates(ctx: CheckContext) -> None:
    """Every controller's update_rate divides the manager's (it runs every k-th cycle)."""
    if ctx.cm is None:
        return
    for name, spec in ctx.cm.controllers.items():
        try:
            rate_divisor(ctx.cm.update_rate, spec.update_rate)
        except ValueError as exc:
            ctx.checker.add((*CM_PATH, "controllers", name, "update_rate"), str(exc))


@check("controller_manager.fallbacks")
def check_fallbacks(ctx: CheckContext) -> None:
    """Every fallback controller is defined, and none is its own fallback."""
    if ctx.cm is None:
        return
    names = list(ctx.cm.controllers)
    for name, spec in ctx.cm.controllers.items():
        for i, fb in enumerate(spec.fallback_controllers):
            path = (*CM_PATH, "controllers", name, "fallback_controllers", i)
            if fb == name:
                ctx.checker.add(path, f"{name} lists itself as a fallback controller")
            elif fb not in ctx.cm.controllers:
                ctx.checker.add(path, f"fallback controller {fb!r} is not defined"
                                      f"{did_you_mean(fb, names)}")


@check("controller_manager.startup")
def check_startup(ctx: CheckContext) -> None:
    """The startup controllers exist, are soft and at most one claims commands.

    Soft means what each type declares (:meth:`ControllerRegistry.kind`); an unknown type
    counts as stiff.
    """
    cm, registry, robot, checker = ctx.cm, ctx.registry, ctx.robot, ctx.checker
    if cm is None:
        return
    names = list(cm.controllers)
    startup = startup_controllers(cm, ctx.params, registry, robot)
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
    modes = [n for n in startup
             if n in ctx.params and claims_commands(raw, ctx.params, n, registry, robot)]
    if len(modes) > 1:
        checker.add(
            (*CM_PATH, "startup_controllers"),
            f"more than one controller claiming commands at startup: {modes}",
        )


# ---------------------------------------------------------- LOADED: bar validate only


@check("mode_manager.joy", Phase.LOADED)
def check_joy_bindings(ctx: CheckContext) -> None:
    """The gamepad bindings are distinct and within the pad's buttons."""
    assert ctx.loaded is not None
    for param, message in binding_problems(ctx.loaded.config.mode_manager.joy):
        ctx.checker.add(("mode_manager", "joy", param), message)


@check("mode_manager.tick_rate", Phase.LOADED)
def check_tick_rate(ctx: CheckContext) -> None:
    """The mode manager ticks no faster than the control loop."""
    assert ctx.loaded is not None
    config = ctx.loaded.config
    if config.mode_manager.tick_rate_hz > config.controller_manager.update_rate:
        ctx.checker.add(("mode_manager", "tick_rate_hz"),
                        f"tick_rate_hz {config.mode_manager.tick_rate_hz} is above the control "
                        f"rate {config.controller_manager.update_rate}")


@check("hardware", Phase.LOADED, opens_files=True)
def check_hardware(ctx: CheckContext) -> None:
    """The hardware section against the robot and the rate (its spec's ``problems()``)."""
    loaded = ctx.loaded
    assert loaded is not None
    for key, message in loaded.config.hardware.problems(
        loaded.robot.joint_limits(), loaded.path.parent,
        loaded.config.controller_manager.update_rate,
    ):
        ctx.checker.add(("hardware", key), message)


@check("controllers.policies", Phase.LOADED, opens_files=True)
def check_policies(ctx: CheckContext) -> None:
    """Each in-process ONNX policy against its controller, the robot and the control rate."""
    from bar.controllers.rl_policy import RLPolicyParams, onnx_problems  # onnxruntime: lazy

    loaded = ctx.loaded
    assert loaded is not None
    rate = loaded.config.controller_manager.update_rate
    for name, params in loaded.params.items():
        if isinstance(params, RLPolicyParams) and params.policy:
            for key, message in onnx_problems(params, loaded.path.parent, rate, name):
                ctx.checker.add((*_params_path(name), key), message)


@check("policy_runner", Phase.LOADED, opens_files=True)
def check_policy_runner(ctx: CheckContext) -> None:
    """The ``policy_runner:`` section against the robot, without starting a runner."""
    from bar.config.policy_runner import runner_problems  # the policy engine: lazy

    assert ctx.loaded is not None
    for key, message in runner_problems(ctx.loaded):
        ctx.checker.add(("policy_runner", key), message)


@check("transport.subscribe", Phase.LOADED)
def check_bridged_topics(ctx: CheckContext) -> None:
    """No topic the stack publishes inside is taken in from Zenoh (a peer could forge it)."""
    loaded = ctx.loaded
    assert loaded is not None
    kinds = {n: ctx.registry.kind_or_stiff(s.type)
             for n, s in loaded.config.controller_manager.controllers.items()}
    for i, message in bridged_topic_problems(loaded.config, kinds, loaded.params):
        ctx.checker.add(("transport", "subscribe", i), message)


# ------------------------------------------------ against the statechart (validate)


def check_support_release_states(
    checker: Checker, hardware: Any, states: Collection[str]
) -> None:
    """``hardware.support.release_on_states`` names states the statechart has."""
    named = (hardware.support.release_on_states
             if isinstance(hardware, MujocoHardwareSpec) and hardware.support is not None else [])
    known = sorted(states)
    for i, state in enumerate(named):
        if state not in states:
            checker.add(("hardware", "support", "release_on_states", i),
                        f"{state!r} is not a state of the statechart{did_you_mean(state, known)} "
                        f"(its states: {', '.join(known)})")
