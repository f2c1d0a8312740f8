"""``bar controllers switch``: a manual switch, allowed by the robot file, through the chart.

Rules, in order (each refusal says which):

1. The robot file must allow it: ``mode_manager.manual_switching: true`` (default false).
2. Mode controllers — those a chart state runs — are the chart's to choose. Activating one
   is turned into the operator intent whose transition from the current state leads to a
   state running it (``--activate damping_controller`` from standby is DAMP), so the chart's
   guards (standby finished, safety ok) and its safety edges decide, exactly as for
   ``bar mode``. Deactivating the running mode controller without activating another is
   refused (the chart always has one; ``bar mode damp`` is the way down). One mode
   controller per request, and not together with other controllers.
3. Other controllers (broadcasters, helpers outside the chart) go through the controller
   manager's ``switch_controller`` with the strictness asked for, in the control thread
   between two ticks. While the safety monitor reports a fault, activating one that claims
   command interfaces is refused.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from bar.control import Strictness
from bar.modes.spec import Intent

if TYPE_CHECKING:
    from bar.runtime.loop import ControlLoop


@dataclass
class SwitchPlan:
    """What the control thread decided: a final answer, or an intent for the chart."""

    ok: bool
    message: str
    intent: str = ""
    activated: list[str] = field(default_factory=list)
    deactivated: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"ok": self.ok, "message": self.message, "intent": self.intent,
                "activated": self.activated, "deactivated": self.deactivated}


def _refuse(message: str) -> SwitchPlan:
    return SwitchPlan(False, "switch refused: " + message)


def plan_switch(loop: ControlLoop, activate: list[str], deactivate: list[str],
                strict: bool) -> SwitchPlan:
    """Decide (and, for non-mode controllers, do) a switch; runs in the control thread."""
    stack = loop.stack
    if not stack.loaded.config.mode_manager.manual_switching:
        return _refuse(f"manual switching is off for {stack.loaded.robot.name}; set "
                       f"mode_manager.manual_switching: true in {stack.loaded.path} to allow it")
    manager, chart, mm = stack.manager, stack.chart, stack.mode_manager
    known = [c.name for c in manager.list_controllers()]
    unknown = [n for n in activate if n not in known]
    if strict:
        unknown += [n for n in deactivate if n not in known]
    if unknown:
        return _refuse(f"no controller {', '.join(unknown)}; loaded: {', '.join(known)}")
    deactivate = [n for n in deactivate if n in known]
    runs: dict[str, list[str]] = {}
    for leaf in chart.leaves():
        controller = chart.controller_of(leaf)
        if controller is not None:
            runs.setdefault(controller, []).append(leaf)
    mode_on = [n for n in activate if n in runs]
    mode_off = [n for n in deactivate if n in runs]
    other_on = [n for n in activate if n not in runs]
    other_off = [n for n in deactivate if n not in runs]
    current = chart.controller_of(mm.state) or ""
    if mode_on:
        if len(mode_on) > 1:
            return _refuse(f"{', '.join(mode_on)} are all mode controllers; the chart runs one "
                           "at a time")
        if other_on or other_off:
            return _refuse("switch mode controllers and other controllers in separate requests")
        target = mode_on[0]
        stray = [n for n in mode_off if n != current]
        if stray and strict:
            return _refuse(f"{', '.join(stray)} is not the running mode controller "
                           f"({current or 'none'})")
        if target == current:
            return SwitchPlan(not strict, f"{target} is already active (state {mm.state})")
        for intent in Intent:
            for t in chart.transitions_from(mm.state, intent.value):
                if chart.controller_of(chart.entry_leaf(t.target)) == target:
                    return SwitchPlan(True, "", intent=intent.value)
        return _refuse(f"the chart has no operator intent from {mm.state} to a state running "
                       f"{target} ({', '.join(runs[target])}); mode controllers follow the chart")
    if mode_off:
        return _refuse(f"{', '.join(mode_off)} is run by the chart (state "
                       f"{', '.join(s for n in mode_off for s in runs[n])}); send an intent "
                       "instead, e.g. bar mode damp")
    if not stack.safety.status.ok:
        stiff = [n for n in other_on if manager.holds_commands(n)]
        if stiff:
            return _refuse(f"safety fault ({stack.safety.status.message}): {', '.join(stiff)} "
                           "would command the joints")
    result = manager.switch_controller(
        activate=other_on, deactivate=other_off,
        strictness=Strictness.STRICT if strict else Strictness.BEST_EFFORT)
    return SwitchPlan(result.ok, result.message, activated=list(result.activated),
                      deactivated=list(result.deactivated))
