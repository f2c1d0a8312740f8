"""A runner from a loaded robot file: the one place that turns config into a RunnerTarget.

:func:`make_runner` is what ``bar policy run`` and ``bar sim``'s in-process fallback call:
it reads the ``policy_runner:`` section (defaults if absent), builds the
:class:`~bar.policy.runner_target.RunnerTarget` and constructs the type the section names,
looked up in the runner registry (:mod:`bar.policy.runners`).
"""

from __future__ import annotations

from pathlib import Path

from bar.config import LoadedConfig
from bar.config.policy_runner import resolve_policy, runner_target
from bar.policy.errors import PolicyError
from bar.policy.runner_spec import PolicyRunnerSpec
from bar.policy.runners import RunnerRegistry, default_runner_registry
from bar.runtime.runner.policy import PolicyRunner
from bar.transport import Bus


def runner_class(name: str, registry: RunnerRegistry | None = None) -> type[PolicyRunner]:
    """The runner class a ``policy_runner.type`` names.

    Raises :class:`~bar.policy.runners.UnknownRunnerType` (with a did-you-mean) or
    :class:`PolicyError` for a type that is not a PolicyRunner: the application drives a
    runner through PolicyRunner's attributes (path, metadata, command topic, stats).
    """
    cls = (registry or default_runner_registry()).resolve(name)
    if not issubclass(cls, PolicyRunner):
        raise PolicyError(f"runner type {name!r} ({cls.__module__}.{cls.__qualname__}) does "
                          "not subclass bar.runtime.runner.PolicyRunner, which bar policy run "
                          "drives")
    return cls


def make_runner(loaded: LoadedConfig, bus: Bus, policy: str | Path | None = None,
                registry: RunnerRegistry | None = None) -> PolicyRunner:
    """The runner the robot file's ``policy_runner`` section describes (defaults if absent)."""
    spec = loaded.config.policy_runner or PolicyRunnerSpec()
    path = resolve_policy(loaded, spec, policy)
    cls = runner_class(spec.type, registry)
    return cls(runner_target(loaded, spec), spec, path, bus)
