"""Runner types by name, like controller types: ``bar/PianoPolicyRunner`` → class.

``policy_runner.type`` in the robot file names a runner type (:mod:`bar.policy.runner_types`
lists the names). The types live in the application layer (:mod:`bar.runtime.runner`);
this module holds what a type must be (:class:`RunnerInterface`) and the registry that
loads one by name, so lower layers (``bar validate``) can ask a type about its spec without
importing the application.
"""

from __future__ import annotations

import importlib.metadata
from abc import ABC, abstractmethod
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bar.policy.errors import PolicyError
from bar.policy.runner_spec import PolicyRunnerSpec
from bar.policy.runner_target import RunnerTarget
from bar.policy.runner_types import UnknownRunnerType, runner_entry_points

if TYPE_CHECKING:
    from bar.transport import Bus


class RunnerInterface(ABC):
    """What a runner type is: built from a target, a spec, a policy file and a bus.

    :class:`bar.runtime.runner.PolicyRunner` implements it; a new runner type usually
    subclasses that and overrides its hooks.
    """

    @abstractmethod
    def __init__(self, target: RunnerTarget, spec: PolicyRunnerSpec, policy: Path,
                 bus: Bus) -> None:
        """Subscribe on ``bus``; raise :class:`PolicyError` when ``policy`` cannot run."""

    @classmethod
    def spec_problems(cls, spec: PolicyRunnerSpec) -> list[tuple[str, str]]:
        """(key under policy_runner, message) for what this type needs and ``spec`` lacks.

        ``bar validate`` reports them; the default needs nothing beyond the schema.
        """
        return []

    @abstractmethod
    def topics_in(self) -> list[str]:
        """Topics the runner reads (what a bridge must bring in)."""

    @abstractmethod
    def topics_out(self) -> list[str]:
        """Topics the runner publishes."""

    @abstractmethod
    def close(self) -> None:
        """Stop receiving."""

    @abstractmethod
    def summary(self) -> dict[str, Any]:
        """What the runner did, JSON-ready."""


class RunnerRegistry:
    """Runner types by name, each class loaded on first use.

    Installed plugins are read once per registry, when it is made.
    """

    def __init__(self) -> None:
        self._refs: dict[str, importlib.metadata.EntryPoint] = runner_entry_points()
        self._classes: dict[str, type[RunnerInterface]] = {}

    def names(self) -> list[str]:
        """Every known type name, sorted (plugins are named here, not loaded)."""
        return sorted(self._refs)

    def resolve(self, type_name: str) -> type[RunnerInterface]:
        """The class for ``type_name``.

        Raises :class:`UnknownRunnerType` for a name nobody declared, and
        :class:`PolicyError` naming the reference for a plugin that does not load or is not
        a RunnerInterface (the other types are unaffected).
        """
        if type_name in self._classes:
            return self._classes[type_name]
        ep = self._refs.get(type_name)
        if ep is None:
            raise UnknownRunnerType(type_name, self.names())
        try:
            cls = ep.load()
        except Exception as exc:  # a broken plugin must not hide the others
            raise PolicyError(f"runner type {type_name!r} ({ep.value}) failed to load: "
                              f"{type(exc).__name__}: {exc}") from None
        if not (isinstance(cls, type) and issubclass(cls, RunnerInterface)):
            raise PolicyError(f"runner type {type_name!r} ({ep.value}) is not a runner: it "
                              "must subclass bar.policy.runners.RunnerInterface (usually "
                              "through bar.runtime.runner.PolicyRunner)")
        self._classes[type_name] = cls
        return cls


def default_runner_registry() -> RunnerRegistry:
    """bar's runner types and those of installed ``bar.runners`` plugins."""
    return RunnerRegistry()
