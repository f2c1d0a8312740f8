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
    """Fallbacks now in effect for it: activated now, or already active and kept (through
    the fallbacks' own fallbacks when one could not be activated). Empty if none: the
    joints it held are written as zero torque."""
    deactivated: tuple[str, ...] = ()
    """Other active controllers deactivated to make room for those fallbacks (they held
    command interfaces a fallback needs)."""


@dataclass(frozen=True, slots=True)
class ControllerInfo:
    """One row of ``list_controllers()``, as ros2_control's ``list_controllers`` answers."""

    name: str
    type: str
    state: LifecycleState
    update_rate: float
    """How often its ``update()`` runs, Hz (a divisor of the manager's rate)."""
    claimed_interfaces: tuple[str, ...]
    """The command interfaces it holds: empty unless it is active."""
    required_command_interfaces: tuple[str, ...]
    """The command interfaces it claims when active, whatever its state."""
    required_state_interfaces: tuple[str, ...]
    fallback_controllers: tuple[str, ...]
