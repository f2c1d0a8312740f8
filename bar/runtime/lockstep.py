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

It never waits for a runner that is not there: not while the runner's Zenoh liveliness
token is absent (a killed runner's disappears when its connection drops), and after a wait
of ``wait_s`` without an answer it stops waiting until the runner answers again. The
``cancelled`` (bar sim: a signal came) ends a wait within 50 ms. The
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
from bar.topics import CONTROLLER_COMMAND

log = logging.getLogger(__name__)
CANCEL_POLL_S = 0.05


@dataclass
class LockstepStats:
    """What the lockstep did."""

    waits: int = 0
    wall_waiting_s: float = 0.0
    timeouts: int = 0
    skipped_not_alive: int = 0

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"waits": self.waits, "wall_waiting_s": round(self.wall_waiting_s, 6),
                "timeouts": self.timeouts, "skipped_not_alive": self.skipped_not_alive}


class RemoteLockstep:
    """``after_write`` hook: wait for the runner's answer to each of its steps."""

    def __init__(self, stack: Stack, controller: str, policy_dt: float,
                 alive: Callable[[], bool], wait_s: float = 1.0,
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
        self._lost = False
        command = CONTROLLER_COMMAND.of(controller)
        self._sub = stack.bus.subscribe(command.name, self._on_command, command.qos)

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

    def __call__(self, t: float) -> None:
        if self.controller.lifecycle_state is not LifecycleState.ACTIVE:
            self._last_grid = None
            return
        grid = policy_step(t, self.policy_dt)  # the runner's own rule: same ticks
        if grid == self._last_grid:
            return
        self._last_grid = grid
        if not self.alive():
            self.stats.skipped_not_alive += 1
            return
        with self._cond:
            if self._lost or self._latest >= t - 1e-9:
                return
            self.stats.waits += 1
            start = time.perf_counter()
            deadline = start + self.wait_s
            answered = False
            while not self.cancelled():  # in slices, so that a stop is not held up
                left = deadline - time.perf_counter()
                if left <= 0:
                    break
                if self._cond.wait_for(lambda: self._latest >= t - 1e-9,
                                       timeout=min(left, CANCEL_POLL_S)):
                    answered = True
                    break
            self.stats.wall_waiting_s += time.perf_counter() - start
            if not answered and not self.cancelled():
                self.stats.timeouts += 1
                self._lost = True
                log.warning("the policy runner did not answer the joint state of t = %.3f s "
                            "within %.1f s of wall time; not waiting for it until it answers "
                            "again", t, self.wait_s)
