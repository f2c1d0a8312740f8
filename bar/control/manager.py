"""The controller manager: loads controllers, switches them, runs them, falls back.

ros2_control's semantics, in one thread. ``switch_controller`` is called from the control
thread between two ``update()`` calls (by the mode manager) and takes effect at once, so
its result is exact: what failed and why, nothing half-done under STRICT. Command
interfaces that no active controller holds are written as zero torque every cycle, and
every command leaves through :class:`CommandLimiter`.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ValidationError

from bar.control.controller import (
    ControllerContext,
    ControllerInterface,
    LifecycleState,
    ReturnType,
)
from bar.control.interfaces import COMMAND_INTERFACES, Claim, InterfaceTable, Loan
from bar.control.limits import CommandLimiter, JointLimits
from bar.control.registry import ControllerRegistry
from bar.control.results import (
    ControllerInfo,
    ControllerLoadError,
    FallbackEvent,
    Strictness,
    SwitchResult,
)
from bar.errors import BarError
from bar.transport import Bus

log = logging.getLogger(__name__)


@dataclass(slots=True)
class _Entry:
    controller: ControllerInterface
    type_name: str
    fallbacks: tuple[str, ...]
    command_claim: Claim
    state_claim: Claim
    command_mask: NDArray[np.bool_]
    command_loan: Loan | None = None
    state_loan: Loan | None = None
    order: int = 0
    last_error: str = ""
    hooks_failed: list[str] = field(default_factory=list)


class ControllerManager:
    """Owns the interface table and every controller of one robot."""

    def __init__(
        self,
        joints: Sequence[JointLimits],
        update_rate: float,
        bus: Bus,
        now: Callable[[], float],
        registry: ControllerRegistry,
        base_dir: Path | None = None,
    ) -> None:
        self.table = InterfaceTable([j.name for j in joints])
        self.base_dir = base_dir
        """Where controllers' relative file paths start (the robot file's directory)."""
        self.limiter = CommandLimiter(joints)
        self.update_rate = float(update_rate)
        self.bus = bus
        self.now = now
        self.registry = registry
        self._entries: dict[str, _Entry] = {}
        self._active: list[_Entry] = []
        self._owner = np.full(self.table.commands.shape, -1, dtype=np.intp)
        self._free = np.ones(self.table.commands.shape, dtype=bool)
        self._any_free = True
        self._run_list: list[Any] = []
        self._fallback_listeners: list[Callable[[FallbackEvent], None]] = []
        self.fallback_events: list[FallbackEvent] = []
        """Every fallback so far, oldest first."""
        self.commands_finite = True
        """Whether the last cycle's commands were all finite before the limiter."""

    # ----------------------------------------------------------------- loading
    def load_controller(
        self,
        name: str,
        type_name: str,
        params: Mapping[str, Any] | BaseModel,
        fallback_controllers: Iterable[str] = (),
    ) -> ControllerInterface:
        """Create a controller (unconfigured). Raises :class:`ControllerLoadError`."""
        if name in self._entries:
            raise ControllerLoadError(f"a controller named {name!r} is already loaded")
        fallbacks = tuple(fallback_controllers)
        if name in fallbacks:
            raise ControllerLoadError(f"{name}: fallback_controllers may not list itself")
        try:
            cls = self.registry.resolve(type_name)
        except BarError as exc:
            raise ControllerLoadError(f"{name}: {exc}") from None
        if isinstance(params, BaseModel):
            validated = params
        else:
            try:
                validated = cls.Params.model_validate(dict(params))
            except ValidationError as exc:
                raise ControllerLoadError(f"{name}: invalid parameters: {exc}") from None
        context = ControllerContext(
            name=name,
            bus=self.bus,
            now=self.now,
            update_rate=self.update_rate,
            robot_joints=self.table.joint_names,
            base_dir=self.base_dir,
        )
        try:
            controller = cls(validated, context)
            command_claim = self.table.command_claim(controller.command_interface_configuration())
            state_claim = self.table.state_claim(controller.state_interface_configuration())
        except ValueError as exc:
            raise ControllerLoadError(f"{name}: {exc}") from None
        except Exception as exc:  # a plugin's bug is a load error, like a failing on_init
            raise ControllerLoadError(
                f"{name}: {type_name} raised {type(exc).__name__} while loading: {exc}"
            ) from exc
        self._entries[name] = _Entry(
            controller=controller,
            type_name=type_name,
            fallbacks=fallbacks,
            command_claim=command_claim,
            state_claim=state_claim,
            command_mask=command_claim.table_mask(len(self.table.joint_names)),
            order=len(self._entries),
        )
        return controller

    def configure_controller(self, name: str) -> ReturnType:
        """unconfigured → inactive. An exception in ``on_configure`` counts as ERROR."""
        entry = self._entries.get(name)
        if entry is None:
            log.error("configure_controller: no controller named %r", name)
            return ReturnType.ERROR
        ctrl = entry.controller
        if ctrl.lifecycle_state is not LifecycleState.UNCONFIGURED:
            log.error("configure_controller: %s is %s", name, ctrl.lifecycle_state.value)
            return ReturnType.ERROR
        result = self._call_hook(entry, "on_configure")
        if result is ReturnType.OK:
            ctrl.lifecycle_state = LifecycleState.INACTIVE
        return result

    def controller(self, name: str) -> ControllerInterface:
        """The controller named ``name`` (KeyError if none)."""
        return self._entries[name].controller

    def list_controllers(self) -> list[ControllerInfo]:
        """Name, type, lifecycle state and claimed interfaces of every controller."""
        return [
            ControllerInfo(
                name=name,
                type=e.type_name,
                state=e.controller.lifecycle_state,
                claimed_interfaces=e.command_claim.names,
                required_state_interfaces=e.state_claim.names,
                fallback_controllers=e.fallbacks,
            )
            for name, e in self._entries.items()
        ]

    def active_controllers(self) -> list[str]:
        """Names of the active controllers, in update order."""
        return [e.controller.name for e in self._active]

    def holds_commands(self, name: str) -> bool:
        """Whether ``name`` claims any command interface (a *mode* controller)."""
        return bool(self._entries[name].command_mask.any())

    def add_fallback_listener(self, listener: Callable[[FallbackEvent], None]) -> None:
        """Call ``listener`` (in the control thread) after every fallback."""
        self._fallback_listeners.append(listener)

    # --------------------------------------------------------------- switching
    def switch_controller(
        self,
        activate: Sequence[str] = (),
        deactivate: Sequence[str] = (),
        strictness: Strictness = Strictness.STRICT,
    ) -> SwitchResult:
        """Deactivate, then activate. Interface conflicts fail under both strictness levels."""
        errors: list[str] = []
        to_deactivate: list[_Entry] = []
        to_activate: list[_Entry] = []
        for name in deactivate:
            entry = self._entries.get(name)
            if entry is None:
                errors.append(f"cannot deactivate {name!r}: no such controller")
            elif entry.controller.lifecycle_state is not LifecycleState.ACTIVE:
                errors.append(f"cannot deactivate {name}: it is not active")
            elif entry not in to_deactivate:
                to_deactivate.append(entry)
        for name in activate:
            entry = self._entries.get(name)
            if entry is None:
                errors.append(f"cannot activate {name!r}: no such controller")
                continue
            state = entry.controller.lifecycle_state
            if state is LifecycleState.ACTIVE and entry not in to_deactivate:
                errors.append(f"cannot activate {name}: it is already active")
            elif state not in (LifecycleState.INACTIVE, LifecycleState.ACTIVE):
                errors.append(f"cannot activate {name}: it is {state.value}, not configured")
            elif problem := self._fallbacks_problem(entry):
                errors.append(f"cannot activate {name}: {problem}")
            elif entry not in to_activate:
                to_activate.append(entry)
        if errors and strictness is Strictness.STRICT:
            return SwitchResult(False, errors=tuple(errors))

        conflicts = self._conflicts(to_activate, to_deactivate)
        if conflicts:
            return SwitchResult(False, errors=tuple(errors + conflicts))

        deactivated = [e.controller.name for e in to_deactivate]
        for entry in to_deactivate:
            self._deactivate(entry)
        activated: list[str] = []
        for entry in to_activate:
            if self._activate(entry):
                activated.append(entry.controller.name)
                continue
            errors.append(f"{entry.controller.name} failed to activate: {entry.last_error}")
            if strictness is Strictness.STRICT:
                self._roll_back(activated, to_deactivate)
                return SwitchResult(False, errors=tuple(errors))
        return SwitchResult(not errors, tuple(activated), tuple(deactivated), tuple(errors))

    def _fallbacks_problem(self, entry: _Entry) -> str:
        for fb in entry.fallbacks:
            fb_entry = self._entries.get(fb)
            if fb_entry is None:
                return f"its fallback controller {fb!r} is not loaded"
            if fb_entry.controller.lifecycle_state not in (
                LifecycleState.INACTIVE,
                LifecycleState.ACTIVE,
            ):
                return f"its fallback controller {fb} is not configured"
        return ""

    def _conflicts(self, activating: list[_Entry], deactivating: list[_Entry]) -> list[str]:
        leaving = {id(e) for e in deactivating}
        held = np.full(self._owner.shape, -1, dtype=np.intp)
        for e in self._active:
            if id(e) not in leaving:
                held[e.command_mask] = e.order
        problems: list[str] = []
        by_order = {e.order: e.controller.name for e in self._entries.values()}
        for e in activating:
            clash = held[e.command_mask]
            taken = clash[clash >= 0]
            if taken.size:
                owners = sorted({by_order[int(o)] for o in taken})
                cells = np.argwhere(e.command_mask & (held >= 0))
                first = self._cell_name(cells[0])
                problems.append(
                    f"{e.controller.name} claims {int(taken.size)} command interfaces already "
                    f"held by {', '.join(owners)} (e.g. {first})"
                )
            held[e.command_mask] = e.order
        return problems

    def _cell_name(self, cell: NDArray[np.intp]) -> str:
        return f"{self.table.joint_names[int(cell[0])]}/{COMMAND_INTERFACES[int(cell[1])]}"

    def _roll_back(self, activated: list[str], deactivated: list[_Entry]) -> None:
        for name in activated:
            self._deactivate(self._entries[name])
        for entry in deactivated:
            if not self._activate(entry):
                log.error("rollback: %s could not be re-activated", entry.controller.name)

    def _activate(self, entry: _Entry) -> bool:
        ctrl = entry.controller
        entry.command_loan = Loan(self.table.commands, entry.command_claim)
        entry.state_loan = Loan(self.table.states, entry.state_claim)
        ctrl.command = entry.command_loan.array
        ctrl.state = entry.state_loan.array
        entry.state_loan.pull()
        entry.command_loan.pull()
        if self._call_hook(entry, "on_activate") is not ReturnType.OK:
            ctrl.command, ctrl.state = np.zeros((0, 5)), np.zeros((0, 3))
            entry.command_loan = entry.state_loan = None
            return False
        ctrl.lifecycle_state = LifecycleState.ACTIVE
        self._owner[entry.command_mask] = entry.order
        self._active.append(entry)
        self._active.sort(key=lambda e: e.order)
        self._refresh_free()
        return True

    def _deactivate(self, entry: _Entry) -> None:
        # The controller is inactive afterwards even if its hook fails: its claims must go.
        self._call_hook(entry, "on_deactivate")
        entry.controller.lifecycle_state = LifecycleState.INACTIVE
        if entry in self._active:
            self._active.remove(entry)
        self._owner[entry.command_mask] = -1
        self.table.commands[entry.command_mask] = 0.0
        entry.command_loan = entry.state_loan = None
        self._refresh_free()

    def _refresh_free(self) -> None:
        np.less(self._owner, 0, out=self._free)
        self._any_free = bool(self._free.any())
        # What update() iterates: bound methods, and no loan copies for views.
        self._run_list = [
            (
                e,
                e.controller.update,
                None if e.state_loan is None or e.state_loan.is_view else e.state_loan.pull,
                None if e.command_loan is None or e.command_loan.is_view else e.command_loan.push,
            )
            for e in self._active
        ]

    def _call_hook(self, entry: _Entry, hook: str) -> ReturnType:
        try:
            result = getattr(entry.controller, hook)()
        except Exception as exc:
            entry.last_error = f"{hook} raised {type(exc).__name__}: {exc}"
            log.exception("%s.%s raised", entry.controller.name, hook)
            return ReturnType.ERROR
        if result is not ReturnType.OK:
            entry.last_error = f"{hook} returned {result}"
            log.error("%s.%s returned %s", entry.controller.name, hook, result)
            return ReturnType.ERROR
        return ReturnType.OK

    # ------------------------------------------------------------------ update
    def update(self, time: float, period: float) -> list[FallbackEvent]:
        """One cycle: every active controller, fallbacks for failures, unclaimed → zero, clamp."""
        failed: list[tuple[_Entry, str]] | None = None
        ok = ReturnType.OK
        for entry, update, pull, push in self._run_list:
            if pull is not None:
                pull()
            try:
                result = update(time, period)
            except Exception as exc:
                log.exception("%s.update raised", entry.controller.name)
                failed = [*(failed or []), (entry, f"update raised {type(exc).__name__}: {exc}")]
                continue
            if result is not ok:
                failed = [*(failed or []), (entry, f"update returned {result}")]
                continue
            if push is not None:
                push()
        events = self._fall_back(failed, time, period) if failed else []
        if self._any_free:
            self.table.commands[self._free] = 0.0
        self.commands_finite = self.limiter.apply(self.table.commands)
        return events

    def _run(self, entry: _Entry, time: float, period: float) -> str:
        state_loan, command_loan = entry.state_loan, entry.command_loan
        assert state_loan is not None and command_loan is not None
        state_loan.pull()
        try:
            result = entry.controller.update(time, period)
        except Exception as exc:
            log.exception("%s.update raised", entry.controller.name)
            return f"update raised {type(exc).__name__}: {exc}"
        if result is not ReturnType.OK:
            return f"update returned {result}"
        command_loan.push()
        return ""

    def _fall_back(
        self, failed: list[tuple[_Entry, str]], time: float, period: float
    ) -> list[FallbackEvent]:
        events: list[FallbackEvent] = []
        for entry, reason in failed:
            name = entry.controller.name
            log.error("%s failed (%s); falling back to %s", name, reason, list(entry.fallbacks))
            self._deactivate(entry)
            activated = self._activate_fallbacks(entry, time, period, visited={name})
            event = FallbackEvent(time, name, reason, tuple(activated))
            events.append(event)
            self.fallback_events.append(event)
        for event in events:
            for listener in self._fallback_listeners:
                try:
                    listener(event)
                except Exception:
                    # A broken listener must not skip the clamp below it nor the other listeners.
                    log.exception("fallback listener %r raised", listener)
        return events

    def _activate_fallbacks(
        self, entry: _Entry, time: float, period: float, visited: set[str]
    ) -> list[str]:
        names = [n for n in entry.fallbacks if n not in visited]
        visited.update(names)
        if not names:
            return []
        result = self.switch_controller(activate=names, strictness=Strictness.STRICT)
        if not result.ok:
            log.error("fallback of %s refused: %s", entry.controller.name, result.message)
            # Fall through to the fallbacks' own fallbacks (damping's is zero torque).
            out: list[str] = []
            for fb in names:
                out += self._activate_fallbacks(self._entries[fb], time, period, visited)
            return out
        activated = list(result.activated)
        # Run the fallbacks in this same cycle so this cycle's commands already come from them.
        for fb in result.activated:
            fb_entry = self._entries[fb]
            reason = self._run(fb_entry, time, period)
            if reason:
                log.error("fallback %s failed at once (%s)", fb, reason)
                activated.remove(fb)
                self._deactivate(fb_entry)
                activated += self._activate_fallbacks(fb_entry, time, period, visited)
        return activated

    # --------------------------------------------------------------- shutdown
    def shutdown(self) -> None:
        """Deactivate every active controller and clean every configured one up."""
        for entry in list(reversed(self._active)):
            self._deactivate(entry)
        for entry in self._entries.values():
            if entry.controller.lifecycle_state is LifecycleState.INACTIVE:
                self._call_hook(entry, "on_cleanup")
            entry.controller.lifecycle_state = LifecycleState.FINALIZED
