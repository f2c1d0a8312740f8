"""Lockstep with a remote policy runner while a simulation runs faster than real time.

``bar sim`` advances simulated time as fast as the CPU allows; a runner in another
process answers in wall time. Left alone, the simulation would race ahead and every
command would arrive late in control time — nondeterministic, and usually stale.

:class:`RemoteLockstep` is an ``after_write`` hook. While the runner's
RemotePolicyController is active, at each tick where the runner steps (each multiple of
its ``policy_dt`` on the control clock, as the runner itself decides) it waits — in wall
time, before the simulated clock advances — for the MITCommand answering that tick's joint
state (the runner stamps it with the state's stamp). The command then arrives at control
time *t* and is applied from tick *t* + 1, every run the same: deterministic, and as fast
as the runner allows.

It waits only for steps the runner knows to answer: the runner publishes nothing while the
stack's last ``/control_mode`` says its controller is inactive, so after a switch to the
runner's controller the lockstep waits from the first policy step whose joint state was
published after ``/control_mode`` announced it. The mode manager publishes before the
controllers run (the broadcaster publishes the joint state), and Zenoh delivers the stack's
messages in order, so the runner has heard the announcement before that step's joint
state. The steps before are idle for the runner in every run alike.

**Resend.** The bridge puts with congestion control DROP, so on a loaded machine a joint
state or its answer can be lost, and waiting longer would not bring it. After ``resend_s``
without an answer the lockstep calls ``resend`` (bar sim: the bridge puts the last IMU,
``/control_mode``, velocity command and joint state again, the same bytes), then
again after twice as long, and so on (at most every :data:`RESEND_MAX_S`). The runner
answers a repeated state of the step it answered last with its cached answer (it never
runs the policy twice for one step) and the controller drops that repeat when it already
has it, so a resend changes nothing but the wall time: the same commands arrive at the
same control ticks on an idle or a loaded machine.

**Thinning.** The bridge sends the runner process only what it steps on
(:class:`PolicyStepGate` for the joint state and IMU) and thins the stack's telemetry that
no remote reader needs at its full rate (:class:`ChangeGate`): ``/control_mode`` and the
velocity command go out on a change, once per policy step while the runner may step, and
on a heartbeat; ``/safety_status`` and the standby state on a change and the heartbeat.
Only in this lockstep case (``lockstep_over``): ``bar run`` and the other runner modes send
everything, and the bus's own subscribers always see every message.

**The bound.** A wait longer than ``wait_s`` (default :data:`WAIT_S`, 30 s of wall time;
``bar sim --runner-timeout``) is an error: logged as one, kept in :attr:`RemoteLockstep.error`
(``bar sim`` ends the run there with it and exits non-zero), and the RemotePolicyController
is failed (:meth:`~bar.controllers.remote_policy.RemotePolicyController.fail`) so the
controller manager falls back to its soft fallback controller and the mode manager follows,
as on any controller fault. The lockstep does not wait again after that.

**A runner still starting** (``starting``, a :class:`RunnerStart`: bar sim starts the
runner process in the background, so that its start-up overlaps the session's first
seconds). At the first policy step the lockstep would wait for, a runner that has not come
up yet is waited for — in wall time, the simulated clock standing still — then sent that
step's inputs again at once (it was not there to hear them), and the step is waited for as
any other. Whether the runner came up long before or just now, it answers the same steps
with the same commands. Past ``wait_s`` without it, or once its process has exited, that
is an error exactly like an unanswered step (the controller fails, the robot goes soft).

Otherwise it never waits for a runner that is not there: not while the runner's Zenoh liveliness
token is absent (a killed runner's disappears when its connection drops; the token is
checked every 50 ms during a wait too); such a step counts in ``skipped_not_alive`` and the
staleness rules take over (they run on the control clock in the controller, so a runner
that dies mid-run leaves the robot in the stale policy within ``stale_command_timeout_ms``
plus a tick of *simulated* time). ``cancelled`` (bar sim: a signal came) ends a wait within
50 ms.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from bar.control import LifecycleState
from bar.controllers.remote_policy import RemotePolicyController
from bar.msgs import ControlMode, SafetyStatus, StandbyState, Twist
from bar.policy.checks import policy_step
from bar.runtime.stack import Stack
from bar.topics import CONTROL_MODE, CONTROLLER_COMMAND
from bar.transport import reliable

log = logging.getLogger(__name__)
CANCEL_POLL_S = 0.05
WAIT_S = 30.0
"""Wall seconds a live runner may take to answer one policy step; longer is an error."""
RESEND_S = 0.02
"""Wall seconds without an answer before the first resend (then doubling)."""
RESEND_MAX_S = 0.5
"""The longest interval between two resends of one wait."""
HEARTBEAT_S = 0.5
"""Control seconds after which a :class:`ChangeGate` lets an unchanged message out again."""


@dataclass
class LockstepStats:
    """What the lockstep did."""

    waits: int = 0
    wall_waiting_s: float = 0.0
    timeouts: int = 0
    """Waits that exceeded the bound (an error: at most 1)."""
    resends: int = 0
    """Times the last state was sent again during a wait."""
    resent_waits: int = 0
    """Waits that needed at least one resend."""
    skipped_not_alive: int = 0
    skipped_not_announced: int = 0
    """Steps before the runner could know its controller is active (it idles on them)."""
    answered_before_wait: int = 0
    """Policy steps whose answer had arrived before the tick ended: no wait at all."""
    longest_wait_s: float = 0.0
    start_wait_s: float = 0.0
    """Wall seconds the simulation stood still for a runner that had not come up yet."""

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready. ``mean_wait_ms``: the per-policy-step round trip the sim waited."""
        mean = self.wall_waiting_s / self.waits if self.waits else 0.0
        return {"waits": self.waits, "wall_waiting_s": round(self.wall_waiting_s, 6),
                "start_wait_s": round(self.start_wait_s, 6),
                "timeouts": self.timeouts, "resends": self.resends,
                "resent_waits": self.resent_waits,
                "skipped_not_alive": self.skipped_not_alive,
                "skipped_not_announced": self.skipped_not_announced,
                "answered_before_wait": self.answered_before_wait,
                "mean_wait_ms": round(mean * 1e3, 3),
                "longest_wait_ms": round(self.longest_wait_s * 1e3, 3)}


class RunnerStart(Protocol):
    """A runner that was started but may not have come up yet (see :class:`RemoteLockstep`)."""

    def wait_up(self, timeout: float) -> bool:
        """Wait up to ``timeout`` wall seconds for it to come up; whether it ever has."""
        ...

    def failure(self) -> str:
        """Why it can no longer come up (its process exited), or ''."""
        ...

    def started_s_ago(self) -> float:
        """Wall seconds since it was started."""
        ...


class PolicyStepGate:
    """True for the first message of each policy step (by its stamp) while ``open()``.

    A :meth:`~bar.transport.zenoh_bridge.ZenohBridge.gate` for the runner's joint-state and
    IMU topics. The runner steps on the first joint state of each policy step and on
    nothing else (:func:`~bar.policy.checks.policy_step`, its own rule), and idles unless
    its controller is active (``open``: :attr:`RemoteLockstep.engaged`): the other states
    would only cost a put, a decode and CPU in both processes. The step is tracked on every
    message, open or not, so a state in the middle of a step never passes as if it were the
    step's first. The first message of a step that found the gate closed is :attr:`held`
    (see :meth:`take_held`); ``on_pass`` is called with each message let through, before
    it goes out.
    """

    def __init__(self, policy_dt: float, open: Callable[[], bool] = lambda: True,
                 on_pass: Callable[[Any], None] | None = None) -> None:
        self.policy_dt = policy_dt
        self.open = open
        self.on_pass = on_pass
        self.held: Any = None
        self._last: int | None = None

    def __call__(self, message: Any) -> bool:
        grid = policy_step(float(message.header.stamp), self.policy_dt)
        if grid == self._last:
            return False
        self._last = grid
        if not self.open():
            self.held = message
            return False
        self.held = None
        if self.on_pass is not None:
            self.on_pass(message)
        return True

    def take_held(self, stamp: float) -> Any:
        """The message held back at ``stamp`` (then forgotten), or None."""
        held = self.held
        if held is None or float(held.header.stamp) != stamp:
            return None
        self.held = None
        return held


_UNSEEN = object()


def _no_change(_message: Any) -> tuple[()]:
    return ()


CONTENT: dict[type, Callable[[Any], object]] = {
    ControlMode: lambda m: (m.state, m.active_controller, m.last_refused_intent,
                            m.last_refusal_reason),
    Twist: lambda m: (tuple(m.linear.tolist()), tuple(m.angular.tolist())),
    SafetyStatus: lambda m: (m.ok, [(f.kind, f.joint) for f in m.faults]),
    StandbyState: lambda m: (m.is_finished, m.segment),
}
"""What a :class:`ChangeGate` compares, per message type: all but the stamp and what only
counts time (``time_in_state``, ``progress``, a fault's measured value)."""


def content_of(kind: type) -> Callable[[Any], object]:
    """The :data:`CONTENT` function of messages of ``kind`` (a type without one: nothing
    counts as a change, only steps and heartbeats let its messages out)."""
    return CONTENT.get(kind, _no_change)


class ChangeGate:
    """A :meth:`~bar.transport.zenoh_bridge.ZenohBridge.gate` that thins a telemetry topic.

    True for a message whose ``content`` differs from the previous message's (at once,
    open or not), for the first message of each policy step while ``open()`` (the runner
    may step: it reads the newest ``/control_mode`` and velocity command at every step, and
    a put lost to congestion control DROP is made good at the next step, as at the full
    rate), for one every ``heartbeat_s`` of control time (a peer such as ``bar topic echo``
    or ``bar mode cmd_vel`` still hears an unchanged topic), and when the stamps go back
    (the stack restarted). Everything else is held back: the same content, which a reader
    of the newest message already has. The step is tracked on every message, as in
    :class:`PolicyStepGate`. :attr:`passed` and :attr:`held_back` count.
    """

    def __init__(self, policy_dt: float, content: Callable[[Any], object],
                 open: Callable[[], bool] = lambda: True,
                 heartbeat_s: float = HEARTBEAT_S) -> None:
        self.policy_dt = policy_dt
        self.content = content
        self.open = open
        self.heartbeat_s = heartbeat_s
        self.passed = 0
        self.held_back = 0
        self._content: object = _UNSEEN
        self._last_grid: int | None = None
        self._stamp = -math.inf
        self._next_beat = -math.inf

    def __call__(self, message: Any) -> bool:
        stamp = float(message.header.stamp)
        grid = policy_step(stamp, self.policy_dt)
        new_step = grid != self._last_grid
        self._last_grid = grid
        content = self.content(message)
        changed = content != self._content
        self._content = content
        back = stamp < self._stamp
        self._stamp = stamp
        if changed or back or stamp >= self._next_beat - 1e-9 or (new_step and self.open()):
            self._next_beat = stamp + self.heartbeat_s
            self.passed += 1
            return True
        self.held_back += 1
        return False


class RemoteLockstep:
    """``after_write`` hook: wait for the runner's answer to each of its steps."""

    def __init__(self, stack: Stack, controller: str, policy_dt: float,
                 alive: Callable[[], bool], wait_s: float = WAIT_S,
                 cancelled: Callable[[], bool] | None = None,
                 resend: Callable[[], object] | None = None,
                 resend_s: float = RESEND_S, starting: RunnerStart | None = None) -> None:
        self.controller = stack.manager.controller(controller)
        self.starting = starting
        self.cancelled = cancelled or (lambda: False)
        self.policy_dt = policy_dt
        self.alive = alive
        self.wait_s = wait_s
        self.resend = resend
        self.resend_s = resend_s
        self.stats = LockstepStats()
        self.error = ""
        """Why the run must end (a wait exceeded the bound); empty while all is well."""
        self._latest = -math.inf
        self._cond = threading.Condition()
        self._last_grid: int | None = None
        self._name = controller
        if isinstance(self.controller, RemotePolicyController):
            self.controller.drop_repeats = True  # a resend may bring an answer twice
        command = CONTROLLER_COMMAND.of(controller)
        self._sub = stack.bus.subscribe(command.name, self._on_command, command.qos)
        self._announced = False  # the last /control_mode said our controller is active
        # Volatile, not CONTROL_MODE.qos: only announcements from now on count.
        self._mode_sub = stack.bus.subscribe(CONTROL_MODE.name, self._on_mode, reliable(4))

    @property
    def engaged(self) -> bool:
        """Whether the runner may step now: its controller is active, or the stack's last
        ``/control_mode`` still says so (the runner idles on every other state)."""
        return self._announced or self.controller.lifecycle_state is LifecycleState.ACTIVE

    def _on_mode(self, msg: Any) -> None:
        # Published in the control thread: no lock needed against __call__.
        self._announced = getattr(msg, "active_controller", "") == self._name

    def _on_command(self, msg: Any) -> None:
        stamp = float(getattr(getattr(msg, "header", None), "stamp", -math.inf))
        with self._cond:
            if stamp > self._latest:
                self._latest = stamp
            self._cond.notify_all()

    def close(self) -> None:
        """Stop listening."""
        self._sub.close()
        self._mode_sub.close()

    def __call__(self, t: float) -> None:
        if self.controller.lifecycle_state is not LifecycleState.ACTIVE or self.error:
            self._last_grid = None
            return
        grid = policy_step(t, self.policy_dt)  # the runner's own rule: same ticks
        if grid == self._last_grid:
            return
        self._last_grid = grid
        if not self._announced:
            self.stats.skipped_not_announced += 1
            return
        if not self.alive():
            if self.starting is None or self.starting.wait_up(0.0):
                self.stats.skipped_not_alive += 1  # it was there and went away
                return
            if not self._await_start(t):
                return
        if self._latest >= t - 1e-9:  # a float read; the answer cannot be taken back
            self.stats.answered_before_wait += 1
            return
        self._wait(t)

    def _await_start(self, t: float) -> bool:
        """Stand still until the runner, needed at ``t``, comes up; False if it never will."""
        starting = self.starting
        assert starting is not None
        start = time.perf_counter()
        deadline = start + self.wait_s
        why = ""
        log.info("waiting for the policy runner to come up: needed at t = %.3f s, started "
                 "%.2f s ago", t, starting.started_s_ago())
        while True:
            if self.cancelled():
                return False  # a stop was asked for: the run ends between two ticks
            if starting.wait_up(max(0.0, min(CANCEL_POLL_S, deadline - time.perf_counter()))):
                break
            why = starting.failure()
            if not why and time.perf_counter() >= deadline:
                self.stats.timeouts += 1
                why = (f"it did not come up within {self.wait_s:g} s of wall time of being "
                       f"needed ({starting.started_s_ago():.1f} s after it was started)")
            if why:
                break
        self.stats.start_wait_s += time.perf_counter() - start
        if why:
            self.error = (f"the policy runner was needed at t = {t:.3f} s and {why}; "
                          f"{self._name} falls back to a soft controller (raise the bound with "
                          "bar sim --runner-timeout on a very slow machine)")
            log.error("%s", self.error)
            if isinstance(self.controller, RemotePolicyController):
                self.controller.fail(self.error)
            return False
        log.info("the policy runner came up; the simulation waited %.3f s for it",
                 time.perf_counter() - start)
        if self.resend is not None:
            self.resend()  # it was not there to hear this step's inputs: at once, not in 20 ms
        return True

    def _answered(self, t: float, timeout: float) -> bool:
        with self._cond:
            return self._cond.wait_for(lambda: self._latest >= t - 1e-9, timeout=timeout)

    def _wait(self, t: float) -> None:
        stats = self.stats
        stats.waits += 1
        start = time.perf_counter()
        deadline = start + self.wait_s
        interval = self.resend_s
        next_resend = start + interval
        resends = 0
        outcome = "cancelled"
        while not self.cancelled():  # in slices, so that a stop is not held up
            now = time.perf_counter()
            if now >= deadline:
                outcome = "timeout"
                break
            if self._answered(t, min(deadline, next_resend, now + CANCEL_POLL_S) - now):
                outcome = "answered"
                break
            if not self.alive():  # killed mid-wait: the staleness rules take over
                outcome = "gone"
                break
            now = time.perf_counter()
            if self.resend is not None and now >= next_resend:
                # Outside the lock: the answer's callback must be able to take it meanwhile.
                self.resend()
                resends += 1
                interval = min(2 * interval, RESEND_MAX_S)
                next_resend = now + interval
        waited = time.perf_counter() - start
        stats.wall_waiting_s += waited
        stats.longest_wait_s = max(stats.longest_wait_s, waited)
        stats.resends += resends
        stats.resent_waits += resends > 0
        if outcome == "gone":
            stats.skipped_not_alive += 1
        elif outcome == "timeout":
            stats.timeouts += 1
            self.error = (f"the policy runner did not answer the joint state of t = {t:.3f} s "
                          f"within {self.wait_s:g} s of wall time (sent again {resends} "
                          f"times); {self._name} falls back to a soft controller (raise the "
                          "bound with bar sim --runner-timeout on a very slow machine)")
            log.error("%s", self.error)
            if isinstance(self.controller, RemotePolicyController):
                self.controller.fail(self.error)
