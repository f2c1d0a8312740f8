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

It never waits for a runner that is not there: not while the
runner's Zenoh liveliness token is absent (a killed runner's disappears when its
connection drops; the token is checked every 50 ms during a wait too), and after a wait
of ``wait_s`` without an answer it stops waiting until the runner answers again (logged as
a warning; docs/performance.md says why this is not yet an error).
The ``cancelled`` (bar sim: a signal came) ends a wait within 50 ms. The
staleness rules are untouched: they run on the control clock in the controller, so a
runner that dies mid-run leaves the robot in the stale policy within
``stale_command_timeout_ms`` plus a tick of *simulated* time.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from bar.control import LifecycleState
from bar.policy.checks import policy_step
from bar.runtime.stack import Stack
from bar.topics import CONTROL_MODE, CONTROLLER_COMMAND
from bar.transport import reliable

log = logging.getLogger(__name__)
CANCEL_POLL_S = 0.05
WAIT_S = 1.0
"""Wall seconds a live runner may take to answer one policy step before it is given up on."""


@dataclass
class LockstepStats:
    """What the lockstep did."""

    waits: int = 0
    wall_waiting_s: float = 0.0
    timeouts: int = 0
    skipped_not_alive: int = 0
    skipped_not_announced: int = 0
    """Steps before the runner could know its controller is active (it idles on them)."""
    answered_before_wait: int = 0
    """Policy steps whose answer had arrived before the tick ended: no wait at all."""
    longest_wait_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready. ``mean_wait_ms``: the per-policy-step round trip the sim waited."""
        mean = self.wall_waiting_s / self.waits if self.waits else 0.0
        return {"waits": self.waits, "wall_waiting_s": round(self.wall_waiting_s, 6),
                "timeouts": self.timeouts, "skipped_not_alive": self.skipped_not_alive,
                "skipped_not_announced": self.skipped_not_announced,
                "answered_before_wait": self.answered_before_wait,
                "mean_wait_ms": round(mean * 1e3, 3),
                "longest_wait_ms": round(self.longest_wait_s * 1e3, 3)}


class RemoteLockstep:
    """``after_write`` hook: wait for the runner's answer to each of its steps."""

    def __init__(self, stack: Stack, controller: str, policy_dt: float,
                 alive: Callable[[], bool], wait_s: float = WAIT_S,
                 cancelled: Callable[[], bool] | None = None) -> None:
        self.controller = stack.manager.controller(controller)
        self.cancelled = cancelled or (lambda: False)
        self.policy_dt = policy_dt
        self.alive = alive
        self.wait_s = wait_s
        self.stats = LockstepStats()
        self._latest = -math.inf
        self._cond = threading.Condition()
        self._last_grid: int | None = None
        self._name = controller
        self._lost = False
        command = CONTROLLER_COMMAND.of(controller)
        self._sub = stack.bus.subscribe(command.name, self._on_command, command.qos)
        self._announced = False  # the last /control_mode said our controller is active
        # Volatile, not CONTROL_MODE.qos: only announcements from now on count.
        self._mode_sub = stack.bus.subscribe(CONTROL_MODE.name, self._on_mode, reliable(4))

    def _on_mode(self, msg: Any) -> None:
        # Published in the control thread: no lock needed against __call__.
        self._announced = getattr(msg, "active_controller", "") == self._name

    def _on_command(self, msg: Any) -> None:
        stamp = float(getattr(getattr(msg, "header", None), "stamp", -math.inf))
        with self._cond:
            if stamp > self._latest:
                self._latest = stamp
                self._lost = False
            self._cond.notify_all()

    def close(self) -> None:
        """Stop listening."""
        self._sub.close()
        self._mode_sub.close()

    def __call__(self, t: float) -> None:
        if self.controller.lifecycle_state is not LifecycleState.ACTIVE:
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
            self.stats.skipped_not_alive += 1
            return
        with self._cond:
            if self._lost:
                return
            if self._latest >= t - 1e-9:
                self.stats.answered_before_wait += 1
                return
            self.stats.waits += 1
            start = time.perf_counter()
            deadline = start + self.wait_s
            answered = gone = False
            while not self.cancelled():  # in slices, so that a stop is not held up
                left = deadline - time.perf_counter()
                if left <= 0:
                    break
                if self._cond.wait_for(lambda: self._latest >= t - 1e-9,
                                       timeout=min(left, CANCEL_POLL_S)):
                    answered = True
                    break
                if not self.alive():  # killed mid-wait: the staleness rules take over
                    gone = True
                    break
            waited = time.perf_counter() - start
            self.stats.wall_waiting_s += waited
            self.stats.longest_wait_s = max(self.stats.longest_wait_s, waited)
        if gone:
            self.stats.skipped_not_alive += 1
        elif not answered and not self.cancelled():
            self.stats.timeouts += 1
            self._lost = True
            log.warning("the policy runner did not answer the joint state of t = %.3f s "
                        "within %.1f s of wall time; not waiting for it until it answers "
                        "again", t, self.wait_s)
