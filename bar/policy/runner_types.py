"""The names of the runner types: bar's and those of ``bar.runners`` plugins.

A runner type is an *entry point*: a name (``policy_runner.type``) and a
``module:attribute`` reference, loaded only when a runner is built
(:class:`bar.policy.runners.RunnerRegistry`). bar's own are declared here rather than in
pyproject.toml because a source checkout that was never pip-installed must still have
them; a third-party package declares its own, with no edit in bar::

    [project.entry-points."bar.runners"]
    "acme/EchoRunner" = "acme_bar.echo:EchoRunner"

A plugin cannot replace a built-in name. Checking a name loads nothing, so the robot
file's schema can check ``policy_runner.type`` without importing the runners.
"""

from __future__ import annotations

import importlib.metadata

from bar.policy.errors import PolicyError
from bar.suggest import closest, did_you_mean

RUNNER_ENTRY_POINT_GROUP = "bar.runners"
DEFAULT_RUNNER = "bar/PolicyRunner"
BUILTIN_RUNNERS: dict[str, str] = {
    DEFAULT_RUNNER: "bar.runtime.runner.policy:PolicyRunner",
    "bar/PianoPolicyRunner": "bar.runtime.runner.piano:PianoPolicyRunner",
}
"""bar's runner types, as entry-point references into the application layer."""


class UnknownRunnerType(PolicyError):
    """No runner type of that name; the message names the closest known one."""

    def __init__(self, type_name: str, known: list[str]) -> None:
        super().__init__(f"unknown runner type {type_name!r}{did_you_mean(type_name, known)} "
                         f"Known types: {known}")
        self.type_name = type_name
        self.known = known
        self.suggestion = closest(type_name, known)


def runner_entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    """Every runner type by name: the built-ins, then installed plugins (read now)."""
    out = {name: importlib.metadata.EntryPoint(name, value, RUNNER_ENTRY_POINT_GROUP)
           for name, value in BUILTIN_RUNNERS.items()}
    for ep in importlib.metadata.entry_points(group=RUNNER_ENTRY_POINT_GROUP):
        out.setdefault(ep.name, ep)  # a plugin never replaces a built-in
    return out


def check_runner_type(type_name: str) -> None:
    """Raise :class:`UnknownRunnerType` unless some package declares ``type_name``."""
    known = runner_entry_points()
    if type_name not in known:
        raise UnknownRunnerType(type_name, sorted(known))
