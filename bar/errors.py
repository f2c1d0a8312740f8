"""The root of bar's exceptions.

Configuration problems are found at load time and raised as :class:`ConfigError`, which
carries every problem found (not just the first). The real-time path never raises to
report an ordinary failure: it returns status codes (:class:`bar.control.ReturnType`) and
named results instead.
"""

from __future__ import annotations

from dataclasses import dataclass


class BarError(Exception):
    """Base class of every exception bar raises on purpose."""


@dataclass(frozen=True, slots=True)
class Location:
    """Where a value came from: file, 1-based line and column."""

    file: str
    line: int
    column: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


@dataclass(frozen=True, slots=True)
class Problem:
    """One thing wrong with a configuration: where, which key, and what."""

    location: Location | None
    path: str
    message: str

    def __str__(self) -> str:
        where = f"{self.location}: " if self.location else ""
        path = f"{self.path}: " if self.path else ""
        return f"{where}{path}{self.message}"

    def as_dict(self) -> dict[str, object]:
        """The machine-readable form used by ``bar validate --format json``."""
        loc = self.location
        return {
            "file": loc.file if loc else None,
            "line": loc.line if loc else None,
            "column": loc.column if loc else None,
            "path": self.path,
            "message": self.message,
        }


class ConfigError(BarError):
    """A configuration could not be accepted; ``problems`` lists everything found."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = problems
        super().__init__("\n".join(str(p) for p in problems))


class HardwareError(BarError):
    """A hardware backend could not start or lost its devices."""
