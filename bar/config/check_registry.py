"""The robot file's cross-checks, each registered once with its name: ``@check("...")``.

A check is a function of a :class:`CheckContext` that adds located problems to
``ctx.checker`` and returns nothing; it never raises for a bad file, so one run reports
everything. It is registered with its name and the phase it runs in::

    @check("controller_manager.update_rates")
    def _update_rates(ctx: CheckContext) -> None:
        ...

* :attr:`Phase.FILE` checks run in every load (:func:`bar.config.check_file`), after the
  schema, on whatever part of the file validated: ``ctx.robot`` and ``ctx.cm`` may be None
  (a ROS 2 parameter file checked on its own has no robot), so a check returns early when
  what it needs is missing.
* :attr:`Phase.LOADED` checks run only in ``bar validate`` (and every command, through
  :func:`bar.validation.load_validated`), on a file that loaded: they open the files it
  names (models, policies), so a plain load stays cheap. ``ctx.loaded`` is set.

Checks run in registration order. bar's own are in :mod:`bar.config.checks`; that module
is the one home of a new check. :func:`registered` lists them (``bar validate`` runs them
all).
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from dataclasses import dataclass, field
from enum import StrEnum
from typing import TYPE_CHECKING, Any

from bar.errors import Problem
from bar.files.yaml_source import KeyPath, Positions, format_path

if TYPE_CHECKING:
    from bar.config.loaded import LoadedConfig
    from bar.config.robot import ControllerManagerSpec, RobotConfig, RobotSpec
    from bar.control import ControllerRegistry
    from bar.controllers.params import ControllerParams

CM_PATH: KeyPath = ("controller_manager",)
"""Where the controller manager's section is (a ROS 2 parameter file's is grafted here)."""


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


class Phase(StrEnum):
    """When a check runs."""

    FILE = "file"
    """In every load, after the schema, on what validated."""
    LOADED = "loaded"
    """In ``bar validate``, on a file that loaded; may open the files it names."""


@dataclass
class CheckContext:
    """What a check may read. FILE checks get what validated; LOADED checks get ``loaded``."""

    checker: Checker
    registry: ControllerRegistry
    data: dict[str, Any] = field(default_factory=dict)
    """The file as read (after the ROS 2 import), for checks of what the schema cannot see."""
    config: RobotConfig | None = None
    """The whole file, when it validated."""
    robot: RobotSpec | None = None
    """The robot, as far as it can be trusted (see :func:`bar.config.schema.trusted_robot`)."""
    cm: ControllerManagerSpec | None = None
    """The controller manager (validated, else its legible parts); None when the set of
    controllers is not known (a ROS 2 parameter file that could not be read)."""
    params: dict[str, ControllerParams] = field(default_factory=dict)
    """Each controller's params that validated and whose controller can be created."""
    validated_params: dict[str, ControllerParams] = field(default_factory=dict)
    """Each controller's params that validated (a superset of ``params``)."""
    loaded: LoadedConfig | None = None
    """The loaded file (LOADED checks only)."""


CheckFn = Callable[[CheckContext], None]


@dataclass(frozen=True)
class Check:
    """One registered check."""

    name: str
    phase: Phase
    run: CheckFn
    doc: str
    opens_files: bool = False
    """It opens the files the robot file names (a model, a policy): skipped by ``bar diagram``,
    which draws the chart and needs none of them (nor MuJoCo or onnxruntime to read them)."""


_CHECKS: dict[str, Check] = {}


def check(name: str, phase: Phase = Phase.FILE, *, opens_files: bool = False
          ) -> Callable[[CheckFn], CheckFn]:
    """Register the decorated function as the check ``name`` (unique) of ``phase``.

    ``opens_files`` marks a check that reads the model or policy files the robot file names.
    """

    def register(fn: CheckFn) -> CheckFn:
        if name in _CHECKS:
            raise ValueError(f"a check named {name!r} is already registered "
                             f"({_CHECKS[name].run.__module__}.{_CHECKS[name].run.__qualname__})")
        doc = (fn.__doc__ or "").strip().splitlines()
        _CHECKS[name] = Check(name, phase, fn, doc[0] if doc else "", opens_files)
        return fn

    return register


def unregister(name: str) -> None:
    """Remove the check ``name`` (a plugin's, or a test's); KeyError if there is none."""
    del _CHECKS[name]


def registered(phase: Phase | None = None) -> list[Check]:
    """The registered checks (of ``phase``), in the order they run.

    bar's own are registered when :mod:`bar.config.checks` is imported (``bar.config``
    imports it).
    """
    return [c for c in _CHECKS.values() if phase is None or c.phase is phase]


def run_checks(phase: Phase, ctx: CheckContext, *, open_files: bool = True,
               skip: Collection[str] = ()) -> None:
    """Run every check of ``phase`` on ``ctx``, in registration order.

    ``open_files=False`` skips the checks that open the files the robot file names; ``skip``
    names checks a command leaves out because it does not use what they check.
    """
    unknown = set(skip) - set(_CHECKS)
    if unknown:
        raise ValueError(f"no such checks to skip: {sorted(unknown)}")
    for c in registered(phase):
        if (open_files or not c.opens_files) and c.name not in skip:
            c.run(ctx)
