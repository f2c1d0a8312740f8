"""The controller manager: loads controllers, switches them, runs them, falls back.

ros2_control's semantics, in one thread. ``switch_controller`` is called from the control
thread between two ``update()`` calls (by the mode manager) and takes effect at once, so
its result is exact: what failed and why, nothing half-done under STRICT. It is two steps
a caller may also take apart: :meth:`~ControllerManager.plan_switch` checks and changes
nothing (a statechart validator asks it), :meth:`~ControllerManager.commit` carries the
plan out. :meth:`~ControllerManager.go_soft` is the one way to leave stiff controllers in
an emergency, and :meth:`~ControllerManager.read` fills the state table from the
hardware's measurement at the start of every tick (ros2_control's resource manager role).
Each controller
runs every k-th manager cycle (its ``update_rate``); command interfaces that no active
controller holds are written as zero torque every cycle, and every command leaves through
:class:`CommandLimiter`. Failures in ``update()`` are handled by
:class:`~bar.control.fallback.FallbackHandler`.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ValidationError

from bar.control.controller import (
    ControllerContext,
    ControllerInterface,
    LifecycleState,
    ReturnType,
)
from bar.control.fallback import FallbackHandler
from bar.control.interfaces import (
    COMMAND_INTERFACES,
    EFFORT,
    POSITION,
    VELOCITY,
    InterfaceTable,
    Loan,
)
from bar.control.limits import CommandLimiter, JointLimits
from bar.control.registry import ControllerRegistry
from bar.control.results import (
    ControllerInfo,
    ControllerLoadError,
    FallbackEvent,
    Strictness,
    SwitchResult,
)
from bar.control.switching import (
    ControllerEntry,
    SwitchPlan,
    fallback_of_active,
    plan_switch,
    rate_divisor,
)
from bar.errors import BarError
from bar.fast_numpy import copyto
from bar.transport import Bus

log = logging.getLogger(__name__)


def _same_view(a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
    """Whether ``a`` and ``b`` are the same elements of memory, in the same order."""
    return bool(a.__array_interface__["data"][0] == b.__array_interface__["data"][0]
                and a.shape == b.shape and a.strides == b.strides)


def _copy_free(loan: Loan | None) -> bool:
    """Whether pulling or pushing ``loan`` does nothing (none, a view, or no rows)."""
    return loan is None or loan.is_view or loan.array.shape[0] == 0


class MeasuredState(Protocol):
    """What :meth:`ControllerManager.read` copies from (a backend's ``HardwareState``)."""

    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    effort: NDArray[np.float64]
    stacked: NDArray[np.float64] | None
    """(3, n) with position, velocity, effort as its rows, when they are its views."""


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
        self._entries: dict[str, ControllerEntry] = {}
        self._active: list[ControllerEntry] = []
        self._next_order = 0
        self._cycle = 0
        """The cycle update() is running, or the next one it will run between cycles."""
        self._owner = np.full(self.table.commands.shape, -1, dtype=np.intp)
        self._free = np.ones(self.table.commands.shape, dtype=bool)
        self._any_free = True
        self._run_list: list[Any] = []
        self._fallback_listeners: list[Callable[[FallbackEvent], None]] = []
        self._fallback = FallbackHandler(
            self._entries, self._active, self._activate, self._deactivate, self._run
        )
        self.fallback_events: list[FallbackEvent] = []
        """Every fallback so far, oldest first."""
        self.commands_finite = True
        """Whether the last cycle's commands were all finite before the limiter."""
        self._generation = 0
        """Counts changes to controllers' states: a plan made before the last one is stale."""
        states = self.table.states
        self._state_columns = (states[:, POSITION], states[:, VELOCITY], states[:, EFFORT])
        self._read_bound: tuple[object, ...] = ()
        self._read_all: NDArray[np.float64] | None = None

    # ------------------------------------------------------------------- read
    def read(self, state: MeasuredState) -> None:
        """Copy the hardware's measured position, velocity and effort into the state table.

        ros2_control's resource manager does this before every update; here the control
        loop calls it right after ``hardware.read()``. No allocation per call: the copy goes
        into the preallocated table, in one ``np.copyto`` when the three arrays are rows of
        the backend's ``stacked`` buffer (checked again only when the arrays change).
        """
        p, v, e, stacked = state.position, state.velocity, state.effort, state.stacked
        bound = self._read_bound
        if not bound or p is not bound[0] or v is not bound[1] or e is not bound[2] \
                or stacked is not bound[3]:
            self._bind_read(p, v, e, stacked)
        if self._read_all is not None:
            copyto(self.table.states, self._read_all)
        else:
            pos, vel, eff = self._state_columns
            copyto(pos, p)
            copyto(vel, v)
            copyto(eff, e)

    def _bind_read(self, p: NDArray[np.float64], v: NDArray[np.float64],
                   e: NDArray[np.float64], stacked: NDArray[np.float64] | None) -> None:
        self._read_all = None
        if stacked is not None and stacked.shape == (3, len(self.table.joint_names)):
            rows = stacked
            if all(_same_view(a, rows[i]) for i, a in enumerate((p, v, e))):
                self._read_all = rows.T  # made once here, so a read allocates nothing
        self._read_bound = (p, v, e, stacked)

    # ----------------------------------------------------------------- loading
    def load_controller(
        self,
        name: str,
        type_name: str,
        params: Mapping[str, Any] | BaseModel,
        fallback_controllers: Iterable[str] = (),
        update_rate: float = 0.0,
    ) -> ControllerInterface:
        """Create a controller (unconfigured). Raises :class:`ControllerLoadError`.

        ``update_rate`` (Hz) must divide the manager's; 0 means the manager's rate.
        """
        if name in self._entries:
            raise ControllerLoadError(f"a controller named {name!r} is already loaded")
        fallbacks = tuple(fallback_controllers)
        if name in fallbacks:
            raise ControllerLoadError(f"{name}: fallback_controllers may not list itself")
        try:
            divisor = rate_divisor(self.update_rate, float(update_rate))
        except ValueError as exc:
            raise ControllerLoadError(f"{name}: update_rate {exc}") from None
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
        rate = self.update_rate / divisor
        context = ControllerContext(
            name=name,
            bus=self.bus,
            now=self.now,
            update_rate=rate,  # the rate its update() is called at, as ros2_control's
            robot_joints=self.table.joint_names,
            base_dir=self.base_dir,
        )
        try:
            with self.bus.owned_by(name, idle=True):
                controller = cls(validated, context)
            command_claim = self.table.command_claim(controller.command_interface_configuration())
            state_claim = self.table.state_claim(controller.state_interface_configuration())
        except ValueError as exc:
            raise ControllerLoadError(f"{name}: {exc}") from None
        except Exception as exc:  # a plugin's bug is a load error, like a failing on_init
            raise ControllerLoadError(
                f"{name}: {type_name} raised {type(exc).__name__} while loading: {exc}"
            ) from exc
        self._entries[name] = ControllerEntry(
            controller=controller,
            type_name=type_name,
            fallbacks=fallbacks,
            command_claim=command_claim,
            state_claim=state_claim,
            command_mask=command_claim.table_mask(len(self.table.joint_names)),
            order=self._next_order,
            update_rate=rate,
            divisor=divisor,
        )
        self._next_order += 1
        self._generation += 1
        return controller

    def configure_controller(self, name: str) -> ReturnType:
        """unconfigured → inactive; an inactive one is cleaned up first (as ros2_control).

        An exception in a hook counts as ERROR. Active or finalized controllers refuse.
        """
        entry = self._entries.get(name)
        if entry is None:
            log.error("configure_controller: no controller named %r", name)
            return ReturnType.ERROR
        ctrl = entry.controller
        if ctrl.lifecycle_state is LifecycleState.INACTIVE:
            if self._call_hook(entry, "on_cleanup") is not ReturnType.OK:
                log.error("configure_controller: %s could not be cleaned up first", name)
                return ReturnType.ERROR
            ctrl.lifecycle_state = LifecycleState.UNCONFIGURED
        if ctrl.lifecycle_state is not LifecycleState.UNCONFIGURED:
            log.error("configure_controller: %s is %s", name, ctrl.lifecycle_state.value)
            return ReturnType.ERROR
        result = self._call_hook(entry, "on_configure")
        if result is ReturnType.OK:
            ctrl.lifecycle_state = LifecycleState.INACTIVE
        return result

    def cleanup_controller(self, name: str) -> ReturnType:
        """inactive → unconfigured through ``on_cleanup``; unconfigured: nothing to do.

        Refused (ERROR) for an active or finalized controller, and for the fallback of an
        active controller (its fallbacks must stay configured while it runs).
        """
        entry = self._entries.get(name)
        if entry is None:
            log.error("cleanup_controller: no controller named %r", name)
            return ReturnType.ERROR
        state = entry.state
        if state is LifecycleState.UNCONFIGURED:
            return ReturnType.OK
        if problem := self._removal_problem(entry):
            log.error("cleanup_controller: %s", problem)
            return ReturnType.ERROR
        result = self._call_hook(entry, "on_cleanup")
        if result is ReturnType.OK:
            entry.controller.lifecycle_state = LifecycleState.UNCONFIGURED
        return result

    def unload_controller(self, name: str) -> ReturnType:
        """Forget a controller; an inactive one is cleaned up first.

        Refused (ERROR) for an active controller and for the fallback of an active one.
        A failing ``on_cleanup`` is logged and the controller unloaded anyway, as
        ros2_control does: it holds nothing and will never run again.
        """
        entry = self._entries.get(name)
        if entry is None:
            log.error("unload_controller: no controller named %r", name)
            return ReturnType.ERROR
        if entry.state is not LifecycleState.FINALIZED and (
            problem := self._removal_problem(entry)
        ):
            log.error("unload_controller: %s", problem)
            return ReturnType.ERROR
        if entry.state is LifecycleState.INACTIVE and (
            self._call_hook(entry, "on_cleanup") is not ReturnType.OK
        ):
            log.warning("unload_controller: %s failed to clean up; unloading it anyway", name)
        entry.controller.lifecycle_state = LifecycleState.FINALIZED
        del self._entries[name]
        self._generation += 1
        return ReturnType.OK

    def _removal_problem(self, entry: ControllerEntry) -> str:
        if entry.state is LifecycleState.ACTIVE:
            return f"{entry.name} is active; deactivate it first"
        if entry.state is LifecycleState.FINALIZED:
            return f"{entry.name} is finalized"
        if users := fallback_of_active(entry.name, self._entries):
            return (f"{entry.name} is a fallback controller of active {', '.join(users)}; "
                    "deactivate those first")
        return ""

    def controller(self, name: str) -> ControllerInterface:
        """The controller named ``name`` (KeyError if none)."""
        return self._entries[name].controller

    def list_controllers(self) -> list[ControllerInfo]:
        """Every controller: name, type, state, rate, interfaces (claimed only while active)."""
        return [
            ControllerInfo(
                name=name,
                type=e.type_name,
                state=e.state,
                update_rate=e.update_rate,
                claimed_interfaces=(
                    e.command_claim.names if e.state is LifecycleState.ACTIVE else ()
                ),
                required_command_interfaces=e.command_claim.names,
                required_state_interfaces=e.state_claim.names,
                fallback_controllers=e.fallbacks,
            )
            for name, e in self._entries.items()
        ]

    def active_controllers(self) -> list[str]:
        """Names of the active controllers, in update order."""
        return [e.name for e in self._active]

    def holds_commands(self, name: str) -> bool:
        """Whether ``name`` claims any command interface (a *mode* controller)."""
        return bool(self._entries[name].command_mask.any())

    def add_fallback_listener(self, listener: Callable[[FallbackEvent], None]) -> None:
        """Call ``listener`` (in the control thread) after every fallback."""
        self._fallback_listeners.append(listener)

    # --------------------------------------------------------------- switching
    def plan_switch(
        self,
        activate: Sequence[str] = (),
        deactivate: Sequence[str] = (),
        strictness: Strictness = Strictness.STRICT,
    ) -> SwitchPlan:
        """What ``switch_controller`` would do, and every problem; changes nothing.

        No lifecycle hook is called and no state, loan or claim changes: a statechart
        validator asks this, and the transition's action commits it.
        """
        return plan_switch(self._entries, self._active, activate, deactivate, strictness,
                           self._cell_name, self._generation)

    def commit(self, plan: SwitchPlan) -> SwitchResult:
        """Carry ``plan`` out: deactivate, then activate, as ``switch_controller``.

        A plan made before the manager last changed (another switch, a fallback, a
        lifecycle call, or a plan made by hand) is planned again from its request first,
        so a commit never acts on stale checks. An activation that fails here (its
        ``on_activate`` errs) fails the switch; under STRICT what was done is rolled back.
        """
        if plan.generation != self._generation:
            plan = self.plan_switch(plan.requested_activate, plan.requested_deactivate,
                                    plan.strictness)
        if not plan.accepted:
            return SwitchResult(False, errors=plan.errors)
        errors = list(plan.errors)
        to_deactivate = [self._entries[name] for name in plan.deactivate]
        for entry in to_deactivate:
            self._deactivate(entry)
        activated: list[str] = []
        for name in plan.activate:
            entry = self._entries[name]
            if self._activate(entry):
                activated.append(entry.name)
                continue
            errors.append(f"{entry.name} failed to activate: {entry.last_error}")
            if plan.strictness is Strictness.STRICT:
                self._roll_back(activated, to_deactivate)
                return SwitchResult(False, errors=tuple(errors))
        return SwitchResult(not errors, tuple(activated), plan.deactivate, tuple(errors))

    def switch_controller(
        self,
        activate: Sequence[str] = (),
        deactivate: Sequence[str] = (),
        strictness: Strictness = Strictness.STRICT,
    ) -> SwitchResult:
        """Deactivate, then activate: :meth:`plan_switch`, then :meth:`commit`.

        Interface conflicts fail under both strictness levels, and so does a name to
        activate that no controller has, as in current ros2_control: a typo must not leave
        only the deactivation done (the robot limp). BEST_EFFORT drops every other problem
        (unknown or inactive names to deactivate, controllers that are unconfigured, already
        active or lack their fallbacks) and does the rest.
        """
        return self.commit(self.plan_switch(activate, deactivate, strictness))

    def mode_controllers(self) -> list[str]:
        """Active controllers that hold command interfaces, in update order."""
        return [e.name for e in self._active if e.command_mask.any()]

    def go_soft(self, reason: str, candidates: Sequence[str]) -> str:
        """Leave every stiff controller now; return the soft one holding, or '' (limp).

        ``candidates`` are soft controllers, preferred first (the chart's error-state
        controller, then its initial state's). The order, one rule for every caller:

        1. the only active mode controller is a candidate already: nothing changes;
        2. else each candidate in turn, STRICT: activate it (unless it is active) and
           deactivate every other mode controller; the first that succeeds holds (a
           failed attempt is rolled back, so the next one starts from the same place);
        3. else every mode controller is deactivated (BEST_EFFORT) and the joints go
           limp: unclaimed command interfaces are written as zero torque.

        Never leaves a stiff controller running. Rare path: it logs what it did.
        """
        active = self.mode_controllers()
        if len(active) == 1 and active[0] in candidates:
            return active[0]
        for candidate in candidates:
            active = self.mode_controllers()
            result = self.switch_controller(
                activate=[] if candidate in active else [candidate],
                deactivate=[c for c in active if c != candidate],
                strictness=Strictness.STRICT,
            )
            if result.ok:
                log.critical("going soft (%s): %s holds", reason, candidate)
                return candidate
            log.error("going soft (%s): %s could not take over: %s", reason, candidate,
                      result.message)
        self.switch_controller(deactivate=self.mode_controllers(),
                               strictness=Strictness.BEST_EFFORT)
        log.critical("going soft (%s): no soft controller could take over; joints limp "
                     "(active now: %s)", reason, self.active_controllers())
        return ""

    def _cell_name(self, cell: NDArray[np.intp]) -> str:
        return f"{self.table.joint_names[int(cell[0])]}/{COMMAND_INTERFACES[int(cell[1])]}"

    def _roll_back(self, activated: list[str], deactivated: list[ControllerEntry]) -> None:
        for name in activated:
            self._deactivate(self._entries[name])
        for entry in deactivated:
            if not self._activate(entry):
                log.error("rollback: %s could not be re-activated", entry.name)

    def _activate(self, entry: ControllerEntry) -> bool:
        self._generation += 1
        ctrl = entry.controller
        entry.command_loan = Loan(self.table.commands, entry.command_claim)
        entry.state_loan = Loan(self.table.states, entry.state_claim)
        ctrl.command = entry.command_loan.array
        ctrl.state = entry.state_loan.array
        entry.state_loan.pull()
        entry.command_loan.pull()
        # Its subscriptions read from now on: the ones with a provider (/imu/data) get the
        # current message before on_activate looks for it.
        self.bus.set_idle(entry.name, False)
        if self._call_hook(entry, "on_activate") is not ReturnType.OK:
            ctrl.command, ctrl.state = np.zeros((0, 5)), np.zeros((0, 3))
            entry.command_loan = entry.state_loan = None
            self.bus.set_idle(entry.name, True)
            return False
        ctrl.lifecycle_state = LifecycleState.ACTIVE
        entry.phase = self._cycle  # its first update() is the next cycle run (or this one)
        self._owner[entry.command_mask] = entry.order
        self._active.append(entry)
        self._active.sort(key=lambda e: e.order)
        self._refresh_free()
        return True

    def _deactivate(self, entry: ControllerEntry) -> None:
        # The controller is inactive afterwards even if its hook fails: its claims must go.
        self._generation += 1
        self._call_hook(entry, "on_deactivate")
        entry.controller.lifecycle_state = LifecycleState.INACTIVE
        self.bus.set_idle(entry.name, True)
        if entry in self._active:
            self._active.remove(entry)
        self._owner[entry.command_mask] = -1
        self.table.commands[entry.command_mask] = 0.0
        entry.command_loan = entry.state_loan = None
        self._refresh_free()

    def _refresh_free(self) -> None:
        np.less(self._owner, 0, out=self._free)
        self._any_free = bool(self._free.any())
        # What update() iterates: bound methods, no loan copies for views or for empty loans
        # (a broadcaster claims no command), and when to run.
        self._run_list = [
            (
                e,
                e.controller.update,
                None if _copy_free(e.state_loan) or e.state_loan is None else e.state_loan.pull,
                None if _copy_free(e.command_loan) or e.command_loan is None
                else e.command_loan.push,
                e.divisor,
                e.phase,
            )
            for e in self._active
        ]

    def _call_hook(self, entry: ControllerEntry, hook: str) -> ReturnType:
        self._generation += 1  # every lifecycle change goes through a hook
        # What it subscribes to in a hook is idle unless it is (becoming) active: see
        # bar.transport.bus; only publishers with a provider skip idle subscriptions.
        idle = hook != "on_activate" and entry.state is not LifecycleState.ACTIVE
        try:
            with self.bus.owned_by(entry.name, idle):
                result = getattr(entry.controller, hook)()
        except Exception as exc:
            entry.last_error = f"{hook} raised {type(exc).__name__}: {exc}"
            log.exception("%s.%s raised", entry.name, hook)
            return ReturnType.ERROR
        if result is not ReturnType.OK:
            entry.last_error = f"{hook} returned {result}"
            log.error("%s.%s returned %s", entry.name, hook, result)
            return ReturnType.ERROR
        return ReturnType.OK

    # ------------------------------------------------------------------ update
    def update(self, time: float, period: float) -> list[FallbackEvent]:
        """One cycle: the controllers due, fallbacks for failures, unclaimed → zero, clamp.

        A controller with divisor k runs when k cycles have passed since its last run and
        gets ``k * period``; between its runs its last commands stay in the table.
        """
        failed: list[tuple[ControllerEntry, str]] | None = None
        ok = ReturnType.OK
        cycle = self._cycle
        for entry, update, pull, push, divisor, phase in self._run_list:
            if divisor != 1 and (cycle - phase) % divisor:
                continue
            if pull is not None:
                pull()
            try:
                result = update(time, period * divisor)
            except Exception as exc:
                log.exception("%s.update raised", entry.name)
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
        self._cycle = cycle + 1
        return events

    def _run(self, entry: ControllerEntry, time: float, period: float) -> str:
        """Run one controller now (a fallback in the failing cycle); '' or why it failed."""
        state_loan, command_loan = entry.state_loan, entry.command_loan
        assert state_loan is not None and command_loan is not None
        state_loan.pull()
        try:
            result = entry.controller.update(time, period * entry.divisor)
        except Exception as exc:
            log.exception("%s.update raised", entry.name)
            return f"update raised {type(exc).__name__}: {exc}"
        if result is not ReturnType.OK:
            return f"update returned {result}"
        command_loan.push()
        return ""

    def _fall_back(
        self, failed: list[tuple[ControllerEntry, str]], time: float, period: float
    ) -> list[FallbackEvent]:
        events = self._fallback.fall_back(failed, time, period)
        self.fallback_events.extend(events)
        for event in events:
            for listener in self._fallback_listeners:
                try:
                    listener(event)
                except Exception:
                    # A broken listener must not skip the clamp below it nor the other listeners.
                    log.exception("fallback listener %r raised", listener)
        return events

    # --------------------------------------------------------------- shutdown
    def shutdown(self) -> None:
        """Deactivate every active controller and clean every configured one up."""
        for entry in list(reversed(self._active)):
            self._deactivate(entry)
        for entry in self._entries.values():
            if entry.state is LifecycleState.INACTIVE:
                self._call_hook(entry, "on_cleanup")
            entry.controller.lifecycle_state = LifecycleState.FINALIZED
