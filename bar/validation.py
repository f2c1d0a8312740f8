"""Everything ``bar validate`` checks, in one place: the robot file, then its statechart.

A path may be a robot file, a ROS 2 controller parameter file, or a statechart file.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from bar.config import LoadedConfig, check_file
from bar.config.bridge_checks import bridged_topic_problems
from bar.config.checks import Checker, claims_commands
from bar.control import ControllerKind, ControllerRegistry
from bar.controllers import default_registry
from bar.errors import ConfigError, Problem
from bar.files.yaml_source import load_yaml
from bar.modes.checks import ControllerFacts, check_chart
from bar.modes.joy import binding_problems
from bar.modes.params import ModeManagerParams
from bar.modes.spec import Chart, load_chart


@dataclass
class Report:
    """The outcome of validating one file."""

    path: Path
    loaded: LoadedConfig | None = None
    chart: Chart | None = None
    problems: list[Problem] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether nothing is wrong."""
        return not self.problems


@dataclass(frozen=True)
class Validated:
    """A robot file that ``bar validate`` passes, and its statechart: ready to build."""

    loaded: LoadedConfig
    chart: Chart


def load_validated(path: str | Path) -> Validated:
    """The validate-then-run guard: :func:`validate_path`, or every problem as one error.

    Every command that runs a robot file starts here, so none runs a file that ``bar
    validate`` refuses. Raises :class:`~bar.errors.ConfigError` listing every problem (the
    CLI prints them, located, without a traceback).
    """
    report = validate_path(path)
    if report.ok and (report.loaded is None or report.chart is None):
        # A statechart or a ROS 2 parameter file passes validate on its own, but runs nothing.
        raise ConfigError([Problem(None, "", f"{path} is not a robot file (a statechart or a "
                                   "ROS 2 parameter file is run through the robot file that "
                                   "names it)")])
    if not report.ok or report.loaded is None or report.chart is None:
        raise ConfigError(report.problems)
    return Validated(report.loaded, report.chart)


def controller_facts(loaded: LoadedConfig) -> ControllerFacts:
    """What the chart checks need from the robot's controllers."""
    registry = default_registry()
    controllers = loaded.config.controller_manager.controllers
    raw = {n: {"type": s.type} for n, s in controllers.items()}
    return ControllerFacts(
        types={n: s.type for n, s in controllers.items()},
        fallbacks={n: list(s.fallback_controllers) for n, s in controllers.items()},
        mode_controllers=frozenset(
            n for n in raw if claims_commands(raw, loaded.params, n, registry, loaded.robot)
        ),
        kinds=controller_kinds({n: s.type for n, s in controllers.items()}, registry),
    )


def controller_kinds(
    types: Mapping[str, str], registry: ControllerRegistry | None = None
) -> dict[str, ControllerKind]:
    """Controller name → the kind its type declares (an unknown type counts as stiff)."""
    registry = registry or default_registry()
    return {name: registry.kind_or_stiff(type_name) for name, type_name in types.items()}


def chart_path(loaded: LoadedConfig) -> Path:
    """Where the robot file's statechart is."""
    return loaded.path.parent / loaded.config.mode_manager.statechart


def _check_policies(checker: Checker, loaded: LoadedConfig) -> None:
    """ONNX policies against their controllers, the robot and the control rate."""
    from bar.config.policy_runner import runner_problems
    from bar.controllers.rl_policy import RLPolicyParams, onnx_problems

    rate = loaded.config.controller_manager.update_rate
    for name, params in loaded.params.items():
        if isinstance(params, RLPolicyParams) and params.policy:
            for key, message in onnx_problems(params, loaded.path.parent, rate, name):
                checker.add(("controller_manager", "controllers", name, "params", key), message)
    for key, message in runner_problems(loaded):
        checker.add(("policy_runner", key), message)


def _is_chart_file(path: Path) -> bool:
    try:
        data, _ = load_yaml(path)
    except ConfigError:
        return False
    return isinstance(data, dict) and "statechart" in data


def _chart_problems_of_broken_file(path: Path) -> list[Problem]:
    """The chart's own problems when the robot file is broken, so one run shows both.

    Without a valid robot file the chart is checked on its own (not against the robot's
    controllers); a chart that cannot be found is left to the robot file's errors.
    """
    try:
        data, _ = load_yaml(path)
    except ConfigError:
        return []
    section = data.get("mode_manager") if isinstance(data, dict) else None
    name = section.get("statechart") if isinstance(section, dict) else None
    if name is None:
        name = ModeManagerParams().statechart
    if not isinstance(name, str):
        return []
    cpath = path.parent / name
    if not cpath.is_file():
        return []
    try:
        return check_chart(load_chart(cpath), _raw_facts(data))
    except ConfigError as exc:
        return exc.problems


def _raw_facts(data: dict[str, object]) -> ControllerFacts | None:
    """Controller facts read straight from the file's text, when they are legible."""
    cm = data.get("controller_manager")
    controllers = cm.get("controllers") if isinstance(cm, dict) else None
    if not isinstance(controllers, dict):
        return None
    types: dict[str, str] = {}
    fallbacks: dict[str, list[str]] = {}
    for name, spec in controllers.items():
        if isinstance(spec, dict) and isinstance(spec.get("type"), str):
            types[str(name)] = spec["type"]
            fb = spec.get("fallback_controllers") or []
            fallbacks[str(name)] = [str(f) for f in fb] if isinstance(fb, list) else []
    kinds = controller_kinds(types)
    modes = frozenset(n for n, k in kinds.items() if k.claims_commands)
    return ControllerFacts(types=types, fallbacks=fallbacks, mode_controllers=modes, kinds=kinds)


def validate_path(path: str | Path) -> Report:
    """Check one file completely."""
    path = Path(path)
    report = Report(path)
    if _is_chart_file(path):
        try:
            report.chart = load_chart(path)
        except ConfigError as exc:
            report.problems = exc.problems
            return report
        report.problems = check_chart(report.chart, None)
        return report
    loaded, problems = check_file(path)
    report.loaded, report.problems = loaded, problems
    if loaded is None:
        report.problems += _chart_problems_of_broken_file(path)
        return report
    checker = Checker(loaded.positions)
    mm = loaded.config.mode_manager
    for param, message in binding_problems(mm.joy):
        checker.add(("mode_manager", "joy", param), message)
    if mm.tick_rate_hz > loaded.config.controller_manager.update_rate:
        checker.add(("mode_manager", "tick_rate_hz"),
                    f"tick_rate_hz {mm.tick_rate_hz} is above the control rate "
                    f"{loaded.config.controller_manager.update_rate}")
    hardware_problems = getattr(loaded.config.hardware, "problems", None)
    if hardware_problems is not None:
        for key, message in hardware_problems(
            loaded.robot.joint_limits(), loaded.path.parent,
            loaded.config.controller_manager.update_rate,
        ):
            checker.add(("hardware", key), message)
    _check_policies(checker, loaded)
    kinds = controller_kinds(
        {n: s.type for n, s in loaded.config.controller_manager.controllers.items()})
    for i, message in bridged_topic_problems(loaded.config, kinds, loaded.params):
        checker.add(("transport", "subscribe", i), message)
    report.problems += checker.problems
    cpath = chart_path(loaded)
    try:
        report.chart = load_chart(cpath)
    except ConfigError as exc:
        if not cpath.is_file():
            checker = Checker(loaded.positions)
            checker.add(("mode_manager", "statechart"), f"statechart file {cpath} does not exist")
            report.problems += checker.problems
        else:
            report.problems += exc.problems
        return report
    report.problems += check_chart(report.chart, controller_facts(loaded))
    if report.problems:
        report.loaded = None
    return report
