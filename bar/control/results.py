"""What the controller manager answers: strictness, switch results, fallback events, rows
of ``list_controllers()``, and its load error — named, documented values, not exceptions on
the real-time path."""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass

from bar.control.controller import LifecycleState
from bar.errors import BarError


class Strictness(enum.Enum):
    """STRICT: any problem fails the whole request. BEST_EFFORT: drop what cannot be done."""

    STRICT = "strict"
    BEST_EFFORT = "best_effort"


class ControllerLoadError(BarError):
    """A controller could not be loaded (unknown type, bad parameters, bad claims)."""


@dataclass(frozen=True, slots=True)
class SwitchResult:
    """What a switch request did: ``ok`` is False when it failed or dropped anything."""

    ok: bool
    activated: tuple[str, ...] = ()
    deactivated: tuple[str, ...] = ()
    errors: tuple[str, ...] = ()

    def __bool__(self) -> bool:
        return self.ok

    @property
    def message(self) -> str:
        """One line for a human."""
        if self.ok:
            return "switched: " + _describe(self.activated, self.deactivated)
        return "switch refused: " + "; ".join(self.errors)


def _describe(activated: Sequence[str], deactivated: Sequence[str]) -> str:
    parts = []
    if deactivated:
        parts.append("deactivated " + ", ".join(deactivated))
    if activated:
        parts.append("activated " + ", ".join(activated))
    return "; ".join(parts) or "nothing to do"


@dataclass(frozen=True, slots=True)
class FallbackEvent:
    """A controller failed in ``update()`` and the manager fell back, in the same cycle."""

    time: float
    failed: str
    reason: str
    activated: tuple[str, ...]
    """Fallbacks now active (empty if none could be activated: those joints go limp)."""


@dataclass(frozen=True, slots=True)
class ControllerInfo:
    """One row of ``list_controllers()``."""

    name: str
    type: str
    state: LifecycleState
    claimed_interfaces: tuple[str, ...]
    required_state_interfaces: tuple[str, ...]
    fallback_controllers: tuple[str, ...]
