"""What the controller manager knows about each controller, and the checks a switch needs.

A :class:`ControllerEntry` is the manager's record of one loaded controller: its claims
as masks over the interface table, its loans while active, its fallbacks and how often it
runs. The functions here answer the questions both a requested switch and a fallback ask
before anything changes: which interfaces clash, who holds the cells a controller needs,
whether a controller's fallbacks are ready, and how many manager cycles one controller
cycle lasts. :func:`plan_switch` puts the checks of a requested switch together into a
:class:`SwitchPlan`: what the switch would deactivate and activate and every problem,
computed without changing anything (the manager's ``commit`` carries a plan out).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from bar.control.controller import ControllerInterface, LifecycleState
from bar.control.interfaces import Claim, Loan
from bar.control.results import Strictness

CONFIGURED = (LifecycleState.INACTIVE, LifecycleState.ACTIVE)


@dataclass(slots=True)
class ControllerEntry:
    """One loaded controller as the manager sees it."""

    controller: ControllerInterface
    type_name: str
    fallbacks: tuple[str, ...]
    command_claim: Claim
    state_claim: Claim
    command_mask: NDArray[np.bool_]
    """The command claim over the whole table (joints × interfaces)."""
    order: int
    """Load order, unique for the manager's lifetime: update order, and the owner id."""
    update_rate: float
    """The rate its ``update()`` runs at, Hz (the manager's rate divided by ``divisor``)."""
    divisor: int = 1
    """It runs every ``divisor``-th manager cycle."""
    phase: int = 0
    """The manager cycle it was activated in: it runs when (cycle - phase) % divisor == 0."""
    command_loan: Loan | None = None
    state_loan: Loan | None = None
    last_error: str = ""
    hooks_failed: list[str] = field(default_factory=list)

    @property
    def name(self) -> str:
        """The controller's name."""
        return self.controller.name

    @property
    def state(self) -> LifecycleState:
        """The controller's lifecycle state."""
        return self.controller.lifecycle_state


def rate_divisor(manager_rate: float, rate: float) -> int:
    """Manager cycles per controller cycle; ``rate`` 0 means the manager's own rate.

    Raises ValueError (the message says why) for a rate that is negative, not finite, above
    the manager's, or that does not divide it: a controller runs on whole manager cycles.
    """
    if not math.isfinite(rate) or rate < 0:
        raise ValueError(f"{rate!r} Hz: must be a finite number of Hz, 0 or more")
    if rate == 0:
        return 1
    if rate > manager_rate * (1 + 1e-9):
        raise ValueError(
            f"{rate:g} Hz is above controller_manager.update_rate "
            f"{manager_rate:g} Hz (a controller cannot run more often than the manager)"
        )
    k = manager_rate / rate
    divisor = round(k)
    if divisor < 1 or abs(k - divisor) > 1e-9 * k:
        raise ValueError(
            f"{rate:g} Hz does not divide controller_manager.update_rate "
            f"{manager_rate:g} Hz (a controller runs every k-th manager cycle; e.g. "
            f"{manager_rate / max(1, math.floor(k)):g} or {manager_rate / math.ceil(k):g} Hz)"
        )
    return divisor


def fallbacks_problem(entry: ControllerEntry, entries: Mapping[str, ControllerEntry]) -> str:
    """Why ``entry`` may not be activated because of its fallbacks ('' if it may)."""
    for fb in entry.fallbacks:
        fb_entry = entries.get(fb)
        if fb_entry is None:
            return f"its fallback controller {fb!r} is not loaded"
        if fb_entry.state not in CONFIGURED:
            return f"its fallback controller {fb} is not configured"
    return ""


def fallback_of_active(name: str, entries: Mapping[str, ControllerEntry]) -> list[str]:
    """Active controllers that list ``name`` among their fallbacks."""
    return [
        e.name for e in entries.values()
        if e.state is LifecycleState.ACTIVE and name in e.fallbacks
    ]


def holders(
    mask: NDArray[np.bool_], active: Iterable[ControllerEntry], exclude: Iterable[str] = ()
) -> list[ControllerEntry]:
    """Active controllers (other than ``exclude``) holding any command cell of ``mask``."""
    skip = set(exclude)
    return [e for e in active if e.name not in skip and bool((e.command_mask & mask).any())]


def command_conflicts(
    activating: Iterable[ControllerEntry],
    deactivating: Iterable[ControllerEntry],
    active: Iterable[ControllerEntry],
    cell_name: Callable[[NDArray[np.intp]], str],
) -> list[str]:
    """Command interfaces wanted by two controllers once the switch is done, as messages.

    A cell clashes when an activating controller claims it and an active controller that
    is not being deactivated holds it, or an earlier controller of the same request claims
    it too.
    """
    leaving = {id(e) for e in deactivating}
    owners: dict[int, str] = {}
    held: NDArray[np.intp] | None = None
    for e in active:
        if id(e) in leaving:
            continue
        if held is None:
            held = np.full(e.command_mask.shape, -1, dtype=np.intp)
        held[e.command_mask] = e.order
        owners[e.order] = e.name
    problems: list[str] = []
    for e in activating:
        if held is None:
            held = np.full(e.command_mask.shape, -1, dtype=np.intp)
        clash = held[e.command_mask]
        taken = clash[clash >= 0]
        if taken.size:
            names = sorted({owners[int(o)] for o in taken})
            first = cell_name(np.argwhere(e.command_mask & (held >= 0))[0])
            problems.append(
                f"{e.name} claims {int(taken.size)} command interfaces already "
                f"held by {', '.join(names)} (e.g. {first})"
            )
        held[e.command_mask] = e.order
        owners[e.order] = e.name
    return problems


@dataclass(frozen=True, slots=True)
class SwitchPlan:
    """What a switch request would do, computed without side effects.

    ``accepted`` says whether a commit would carry it out at all; a refused plan (STRICT
    with any problem, an unknown name to activate, or an interface conflict) would change
    nothing. An accepted BEST_EFFORT plan may still list ``errors``: what it drops. ``ok``
    is what the switch's result would say if every activation then succeeds.
    """

    activate: tuple[str, ...]
    """What a commit would activate, in this order (after the deactivations)."""
    deactivate: tuple[str, ...]
    """What a commit would deactivate, in this order."""
    strictness: Strictness
    errors: tuple[str, ...] = ()
    accepted: bool = True
    requested_activate: tuple[str, ...] = ()
    """The request as asked (a commit re-plans it if the manager changed since)."""
    requested_deactivate: tuple[str, ...] = ()
    generation: int = -1
    """The manager's change counter when planned; -1 for a plan made by hand."""

    @property
    def ok(self) -> bool:
        """Accepted, and nothing in the request is dropped."""
        return self.accepted and not self.errors

    @property
    def message(self) -> str:
        """One line for a human, worded as a :class:`SwitchResult` of the same switch."""
        if self.ok:
            return "switch planned: " + _describe(self.activate, self.deactivate)
        return "switch refused: " + "; ".join(self.errors)


def _describe(activate: Sequence[str], deactivate: Sequence[str]) -> str:
    parts = []
    if deactivate:
        parts.append("deactivate " + ", ".join(deactivate))
    if activate:
        parts.append("activate " + ", ".join(activate))
    return "; ".join(parts) or "nothing to do"


def plan_switch(
    entries: Mapping[str, ControllerEntry],
    active: Sequence[ControllerEntry],
    activate: Sequence[str],
    deactivate: Sequence[str],
    strictness: Strictness,
    cell_name: Callable[[NDArray[np.intp]], str],
    generation: int = -1,
) -> SwitchPlan:
    """Check a switch request against the manager's controllers; change nothing.

    Interface conflicts refuse the plan under both strictness levels, and so does a name
    to activate that no controller has, as in current ros2_control: a typo must not leave
    only the deactivation done (the robot limp). BEST_EFFORT drops every other problem
    (unknown or inactive names to deactivate, controllers that are unconfigured, already
    active or lack their fallbacks) and keeps the rest.
    """
    errors: list[str] = []
    unknown = False
    to_deactivate: list[ControllerEntry] = []
    to_activate: list[ControllerEntry] = []
    for name in deactivate:
        entry = entries.get(name)
        if entry is None:
            errors.append(f"cannot deactivate {name!r}: no such controller")
        elif entry.state is not LifecycleState.ACTIVE:
            errors.append(f"cannot deactivate {name}: it is not active")
        elif entry not in to_deactivate:
            to_deactivate.append(entry)
    for name in activate:
        entry = entries.get(name)
        if entry is None:
            unknown = True
            errors.append(f"cannot activate {name!r}: no such controller")
            continue
        state = entry.state
        if state is LifecycleState.ACTIVE and entry not in to_deactivate:
            errors.append(f"cannot activate {name}: it is already active")
        elif state not in CONFIGURED:
            errors.append(f"cannot activate {name}: it is {state.value}, not configured")
        elif problem := fallbacks_problem(entry, entries):
            errors.append(f"cannot activate {name}: {problem}")
        elif entry not in to_activate:
            to_activate.append(entry)
    refused = bool(errors) and (strictness is Strictness.STRICT or unknown)
    if not refused:
        conflicts = command_conflicts(to_activate, to_deactivate, active, cell_name)
        refused = bool(conflicts)
        errors += conflicts
    return SwitchPlan(
        activate=() if refused else tuple(e.name for e in to_activate),
        deactivate=() if refused else tuple(e.name for e in to_deactivate),
        strictness=strictness,
        errors=tuple(errors),
        accepted=not refused,
        requested_activate=tuple(activate),
        requested_deactivate=tuple(deactivate),
        generation=generation,
    )
