"""Falling back when controllers fail in ``update()``, as ros2_control's ``update()`` does.

All controllers that failed in one cycle are deactivated first; then the de-duplicated
union of their ``fallback_controllers`` is activated once. A fallback that is already
active stays active; an active controller holding command interfaces a fallback needs is
deactivated to make room. bar is stricter than ros2_control in two ways: the fallbacks run
in the failing cycle itself (so this cycle's commands already come from them), and a
fallback that cannot be activated, or fails at once, hands over to its own fallbacks in
the same cycle (damping → zero torque), never to nothing while a safer controller is there.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from bar.control.controller import LifecycleState
from bar.control.results import FallbackEvent
from bar.control.switching import ControllerEntry, holders

log = logging.getLogger("bar.control.manager")


@dataclass(slots=True)
class _Round:
    """Bookkeeping of one fallback: who is wanted on whose behalf, and what happened."""

    visited: set[str]
    origins: dict[str, set[str]] = field(default_factory=dict)
    """Fallback name → the failed controllers it stands in for (through chains too)."""
    rank: dict[str, int] = field(default_factory=dict)
    """Fallback name → when it was first wanted (the order events list them in)."""
    queue: list[str] = field(default_factory=list)
    in_effect: list[str] = field(default_factory=list)
    made_room: list[tuple[str, str]] = field(default_factory=list)
    """(controller deactivated to make room, the fallback it made room for)."""

    def want(self, names: Iterable[str], origin: Iterable[str]) -> None:
        """Ask for ``names`` on behalf of the failed controllers ``origin``."""
        for name in names:
            self.origins.setdefault(name, set()).update(origin)
            self.rank.setdefault(name, len(self.rank))
            if name not in self.visited:
                self.visited.add(name)
                self.queue.append(name)


class FallbackHandler:
    """Carries out fallbacks for a controller manager, through the manager's own steps."""

    def __init__(
        self,
        entries: dict[str, ControllerEntry],
        active: list[ControllerEntry],
        activate: Callable[[ControllerEntry], bool],
        deactivate: Callable[[ControllerEntry], None],
        run: Callable[[ControllerEntry, float, float], str],
    ) -> None:
        self._entries = entries
        self._active = active
        self._activate = activate
        self._deactivate = deactivate
        self._run = run

    def fall_back(
        self, failed: Sequence[tuple[ControllerEntry, str]], time: float, period: float
    ) -> list[FallbackEvent]:
        """Replace the ``failed`` controllers (with why) by their fallbacks, this cycle."""
        for entry, reason in failed:
            log.error("%s failed (%s); falling back to %s", entry.name, reason,
                      list(entry.fallbacks))
        # Every failed controller goes first, so a fallback they share finds its interfaces
        # free instead of held by the next failed controller.
        for entry, _ in failed:
            self._deactivate(entry)
        rnd = _Round(visited={e.name for e, _ in failed})
        for entry, _ in failed:
            rnd.want(entry.fallbacks, (entry.name,))
        while rnd.queue:
            batch, rnd.queue = rnd.queue, []
            self._settle(batch, rnd, time, period)
        events = []
        for entry, reason in failed:
            mine = sorted((n for n in rnd.in_effect if entry.name in rnd.origins[n]),
                          key=rnd.rank.__getitem__)
            room = tuple(dict.fromkeys(
                d for d, fb in rnd.made_room if entry.name in rnd.origins[fb]))
            events.append(FallbackEvent(time, entry.name, reason, tuple(mine), room))
        return events

    def _settle(self, batch: list[str], rnd: _Round, time: float, period: float) -> None:
        """Activate one round of wanted fallbacks; what cannot be hands over to its own."""
        candidates: list[ControllerEntry] = []
        for name in batch:
            entry = self._entries.get(name)
            if entry is None:
                log.error("fallback controller %s is not loaded", name)
            elif entry.state is LifecycleState.ACTIVE:
                rnd.in_effect.append(name)  # already active: it stays, as in ros2_control
            elif entry.state is not LifecycleState.INACTIVE:
                log.error("fallback controller %s is %s, not configured", name,
                          entry.state.value)
                rnd.want(entry.fallbacks, rnd.origins[name])
            else:
                candidates.append(entry)
        if not candidates:
            return
        # A fallback never displaces another fallback: among the ones wanted, the first
        # asked for wins a clash and the later one hands over to its own fallbacks.
        claimed = np.zeros_like(candidates[0].command_mask)
        for name in rnd.in_effect:
            claimed |= self._entries[name].command_mask
        accepted: list[ControllerEntry] = []
        for entry in candidates:
            if (entry.command_mask & claimed).any():
                log.error("fallback %s needs command interfaces another fallback holds", entry.name)
                rnd.want(entry.fallbacks, rnd.origins[entry.name])
                continue
            claimed |= entry.command_mask
            accepted.append(entry)
        keep = set(rnd.in_effect) | {e.name for e in accepted}
        for entry in accepted:
            for holder in holders(entry.command_mask, list(self._active), exclude=keep):
                log.error("deactivating %s: it holds command interfaces fallback %s needs",
                          holder.name, entry.name)
                self._deactivate(holder)
                rnd.made_room.append((holder.name, entry.name))
        for entry in accepted:
            if not self._activate(entry):
                log.error("fallback %s failed to activate (%s)", entry.name, entry.last_error)
                rnd.want(entry.fallbacks, rnd.origins[entry.name])
                continue
            # Run it in this same cycle so this cycle's commands already come from it.
            reason = self._run(entry, time, period)
            if reason:
                log.error("fallback %s failed at once (%s)", entry.name, reason)
                self._deactivate(entry)
                rnd.want(entry.fallbacks, rnd.origins[entry.name])
                continue
            rnd.in_effect.append(entry.name)
