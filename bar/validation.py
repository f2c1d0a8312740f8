"""Everything ``bar validate`` checks, in one place: the robot file, then its statechart.

:func:`validate_path` is the whole of it, in this order:

1. the robot file's load (:func:`bar.config.check_file`: read, ROS 2 import, schema, and
   every ``Phase.FILE`` check registered in :mod:`bar.config.checks`);
2. on a file that loaded, the ``Phase.LOADED`` checks, which open the files it names
   (hardware model, ONNX policies, the policy runner's inputs:
   :func:`bar.config.load.check_loaded`);
3. its statechart: read, then every chart check against the robot's controllers
   (:func:`bar.modes.checks.check_chart`). When the robot file is broken, the chart is
   still checked on its own, so one run shows both.

A path may be a robot file, a ROS 2 controller parameter file (step 1 without a robot), or a
statechart file (step 3 alone). :func:`load_validated` is the guard every command that runs
a robot file goes through: it runs :func:`validate_path` and refuses on any problem.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from bar.config import LoadedConfig, check_file
from bar.config.check_registry import Checker
from bar.config.checks import check_support_release_states
from bar.config.load import check_loaded
from bar.config.schema import claims_commands
from bar.control import ControllerKind, ControllerRegistry
from bar.controllers import default_registry
from bar.errors import ConfigError, Problem
from bar.files.regular import read_regular_file
from bar.files.yaml_source import MAX_BYTES, load_yaml
from bar.modes.checks import ControllerFacts, check_chart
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


def load_validated(path: str | Path, *, skip: Collection[str] = ()) -> Validated:
    """The validate-then-run guard: :func:`validate_path`, or every problem as one error.

    Every command that runs a robot file starts here, so none runs a file that ``bar
    validate`` refuses. Raises :class:`~bar.errors.ConfigError` listing every problem (the
    CLI prints them, located, without a traceback). ``skip`` names checks of parts the
    command does not run (the policy runner process runs neither the hardware nor the
    stack's in-process policies).
    """
    report = validate_path(path, skip=skip)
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


def _is_chart_file(path: Path) -> bool:
    # A chart has a top-level ``statechart`` key, so its text holds the word; a robot file
    # usually does not. Looking for it in the bytes first spares such a file a second full
    # parse (the round-trip YAML parser was 40% of validating bar_lite, imports aside).
    try:
        if b"statechart" not in read_regular_file(path, MAX_BYTES):
            return False
    except OSError:
        return False  # load_yaml would fail to read it too; check_file reports why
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


def validate_path(path: str | Path, *, open_files: bool = True,
                  skip: Collection[str] = ()) -> Report:
    """Check one file completely.

    ``open_files=False`` (``bar diagram``) leaves out the checks that open the model and
    policy files the robot file names: drawing the chart needs none of them. ``skip``
    leaves out the named checks (:func:`load_validated`).
    """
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
    report.problems += check_loaded(loaded, open_files=open_files, skip=skip)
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
    checker = Checker(loaded.positions)
    check_support_release_states(checker, loaded.config.hardware, report.chart.states)
    report.problems += checker.problems
    if report.problems:
        report.loaded = None
    return report
