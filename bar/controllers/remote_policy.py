"""``bar/RemotePolicyController``: the thin executor of a policy that runs elsewhere.

Subscribes ``~/command`` (MITCommand, reliable, depth 4). The subscription callback — in
whatever thread delivers the message — checks it and stamps its *arrival* on the control
clock; a good command goes to ``update()`` through a :class:`RealtimeBuffer`. A command is
rejected (and counted, and reported at most once per ``REPORT_INTERVAL_S``) when its
``joint_names`` differ from the claimed order, any array is not len(joints) long, or any
value is not finite.

A valid command that arrives while the controller is not active is counted in
``while_inactive``, not in ``accepted``, and dropped: it is never executed (a runner that has
not yet heard ``/control_mode`` may still be publishing).

``update()`` writes the newest command that arrived after this activation while it is
fresh — a command that arrived before activation is never executed, so a runner that kept
publishing while the controller was inactive cannot make the arm jump on START — at most
``stale_command_timeout_ms`` old, measured from arrival, never from ``header.stamp``. When
there is no fresh command it applies ``stale_command_policy``:

* ``passive``: position = measured position, velocity 0, effort 0, stiffness 0,
  damping = ``passive_damping`` — soft, lightly damped, holding nothing;
* ``hold``: position = the last valid command's position, velocity 0, effort 0, and the
  last valid command's stiffness and damping. Before any valid command arrives in this
  activation, ``hold`` behaves as ``passive``: there is nothing to hold.

Two hooks for ``bar sim``'s lockstep (:mod:`bar.runtime.lockstep`), off otherwise:

* :attr:`RemotePolicyController.drop_repeats` — a command whose ``header.stamp`` is that of
  the command received just before is a repeat (the runner answering the lockstep's resend
  of a state it had answered): dropped and counted in ``repeats``, so it neither refreshes
  the arrival time nor counts as accepted, and the counts are the same on any machine load;
* :meth:`RemotePolicyController.fail` — the next ``update()`` returns ERROR, so the
  controller manager falls back (``fallback_controllers``, a soft controller) and the mode
  manager follows, as on any controller fault. A new activation clears it.
"""

from __future__ import annotations

import logging
import math
import time as _time
from collections import Counter
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from bar.control import (
    DAMPING,
    POSITION,
    STIFFNESS,
    ControllerKind,
    LifecycleState,
    ReturnType,
)
from bar.controllers.mode_controller import ModeController
from bar.controllers.params import ControllerParams
from bar.msgs import MITCommand
from bar.topics import CONTROLLER_COMMAND
from bar.transport import RealtimeBuffer

REPORT_INTERVAL_S = 1.0
_FIELDS = ("position", "velocity", "effort", "stiffness", "damping")


class RemotePolicyParams(ControllerParams):
    """Parameters of ``bar/RemotePolicyController``."""

    stale_command_policy: Literal["passive", "hold"] = Field(
        default="passive", description="What to write when no fresh command is there."
    )
    stale_command_timeout_ms: int = Field(
        default=100,
        ge=1,
        le=10_000,
        description="Staleness window (ms, [1, 10000]) from the command's arrival at the "
        "subscription.",
    )
    passive_damping: float = Field(
        default=1.0, ge=0.0, le=1000,
        description="bar: K_d (N m s/rad, [0, 1000]) of the passive stale policy.",
    )


class RemotePolicyController(ModeController):
    """Executes MIT commands from ``~/command`` with staleness and validity checks."""

    Params = RemotePolicyParams
    kind = ControllerKind.POLICY
    params: RemotePolicyParams

    def on_configure(self) -> ReturnType:
        n = len(self.params.joints)
        self._joint_names = list(self.params.joints)
        self._timeout = self.params.stale_command_timeout_ms / 1000.0
        self._hold = self.params.stale_command_policy == "hold"
        # (arrival on the control clock, the command as a joints × 5 table, sequence number)
        self.buffer: RealtimeBuffer[tuple[float, NDArray[np.float64], int]] = RealtimeBuffer()
        self._received = 0
        self._accept_after = 0
        self.accepted = 0
        self.while_inactive = 0
        """Valid commands that arrived while the controller was not active (dropped)."""
        self.rejected = 0
        self.rejections: Counter[str] = Counter()
        self.stale_events = 0
        """How many times the command went from fresh to stale."""
        self.drop_repeats = False
        """Drop a command stamped as the one received just before (see the module docstring)."""
        self.repeats = 0
        self._last_stamp = math.nan
        self.failure = ""
        """Why :meth:`fail` was called; update() returns ERROR while it is set."""
        self._last_report = -math.inf
        self._unreported = 0
        self._last_valid = np.zeros((n, 5))
        self._have_valid = False
        self._fresh = False
        self._report_log = logging.getLogger(f"bar.controller.{self.name}.rejections")
        self._sub = self.context.bus.subscribe(
            self.context.topic(CONTROLLER_COMMAND.private), self.on_command, CONTROLLER_COMMAND.qos
        )
        return ReturnType.OK

    def on_cleanup(self) -> ReturnType:
        self._sub.close()
        return ReturnType.OK

    # -- subscription side (any thread) ------------------------------------
    def on_command(self, msg: MITCommand) -> None:
        """Check ``msg``, stamp its arrival, and hand it to the control loop."""
        arrival = self.context.now()
        if self.drop_repeats:
            stamp = getattr(getattr(msg, "header", None), "stamp", math.nan)
            if stamp == self._last_stamp:  # never for NaN: NaN is no stamp
                self.repeats += 1
                return
            self._last_stamp = stamp
        reason = self._check(msg)
        if reason:
            self._reject(reason)
            return
        if self.lifecycle_state is not LifecycleState.ACTIVE:
            self.while_inactive += 1
            return
        table = np.empty((len(self._joint_names), 5))
        for column, field in enumerate(_FIELDS):
            table[:, column] = getattr(msg, field)
        self.accepted += 1
        self._received += 1
        self.buffer.write((arrival, table, self._received))

    def _check(self, msg: MITCommand) -> str:
        if not isinstance(msg, MITCommand):
            return f"not an MITCommand but {type(msg).__name__}"
        try:
            names = list(msg.joint_names)
        except TypeError:
            return "joint_names is not a list of names"
        if names != self._joint_names:
            return "joint_names differ from the claimed order"
        n = len(self._joint_names)
        for field in _FIELDS:
            try:
                values = np.asarray(getattr(msg, field), dtype=float)
            except (TypeError, ValueError):
                return f"{field} is not an array of numbers"
            if values.shape != (n,):
                return f"{field} has shape {values.shape}; joints has {n}"
            if not np.isfinite(values).all():
                return f"{field} holds a non-finite value"
        return ""

    def _reject(self, reason: str) -> None:
        self.rejected += 1
        self.rejections[reason] += 1
        self._unreported += 1
        now = _time.monotonic()
        if now - self._last_report >= REPORT_INTERVAL_S:
            self._report_log.warning(
                "%s: rejected %d MITCommand(s) since last report (%d in all); latest: %s",
                self.name, self._unreported, self.rejected, reason,
            )
            self._last_report = now
            self._unreported = 0

    def fail(self, reason: str) -> None:
        """Make the next ``update()`` fail (any thread): the manager falls back to soft."""
        self.failure = reason

    # -- real-time side ------------------------------------------------------
    def on_activate(self) -> ReturnType:
        self.failure = ""
        self._have_valid = False
        self._fresh = False
        # A command that arrived before this activation was meant for another moment (the
        # runner computes commands whether or not we are active): never execute it.
        self._accept_after = self._received
        return ReturnType.OK

    def update(self, time: float, period: float) -> ReturnType:
        if self.failure:
            return ReturnType.ERROR
        entry = self.buffer.read()
        if (
            entry is not None
            and entry[2] > self._accept_after
            and time - entry[0] <= self._timeout
        ):
            np.copyto(self.command, entry[1])
            if self._hold:
                np.copyto(self._last_valid, entry[1])
                self._have_valid = True
            self._fresh = True
            return ReturnType.OK
        if self._fresh:
            self.stale_events += 1
            self._fresh = False
        cmd = self.command
        if self._hold and self._have_valid:
            cmd.fill(0.0)
            cmd[:, POSITION] = self._last_valid[:, POSITION]
            cmd[:, STIFFNESS] = self._last_valid[:, STIFFNESS]
            cmd[:, DAMPING] = self._last_valid[:, DAMPING]
        else:
            cmd.fill(0.0)
            cmd[:, POSITION] = self.state[:, POSITION]
            cmd[:, DAMPING] = self.params.passive_damping
        return ReturnType.OK
