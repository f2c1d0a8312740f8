"""The base velocity command: gamepad sticks and ``/cmd_vel`` requests → ``/velocity_command``.

Requests come from anywhere as :class:`~bar.msgs.Twist` on **``/cmd_vel``** (the ROS
name): ``bar mode cmd_vel VX VY WZ`` over Zenoh, a script entry ``T:cmd_vel:VX:VY:WZ``,
the ROS 2 bridge, any node on the bus. The gamepad's sticks are another source: axis
``joy.velocity_axes[i]`` times ``joy.velocity_signs[i]``, a deadzone (``|a|`` below
``joy.velocity_deadzone`` reads 0, the rest is rescaled to [0, 1]), then full stick is the
range's high end (forward) or low end (back). The sticks count only when they move, so a
pad at rest does not override a request from elsewhere; the newest change wins.

:class:`VelocityCommander` — owned by the mode manager, in the control thread — turns
these into the one command the policies see, published as a Twist on
**``/velocity_command``** (linear x = vx, linear y = vy, angular z = yaw rate) at once when
it changes and at the mode manager's rate (so a runner that joins late catches up):

* every component is **clamped** to its range (``joy.velocity_ranges``, default the
  policy's ``command_ranges``); a request with a non-finite value is dropped and counted;
* it is **zero** after every statechart transition (DAMP, a fault or a fallback, LOAD, and
  entering a policy state too: a robot starts standing and walks when told to), while the
  safety monitor reports a fault, and when a gamepad that was publishing is lost.
  A request must come after that to move again; a stick held through it counts again
  when it moves.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from bar.modes.params import JoyBindings
from bar.msgs import Header, Twist
from bar.policy.command import (
    CMD_VEL_TOPIC,
    DEFAULT_RANGES,
    VELOCITY_COMMAND_TOPIC,
    request_values,
    resolve_ranges,
)
from bar.transport import Bus, RealtimeBuffer, reliable

__all__ = ["CMD_VEL_TOPIC", "DEFAULT_RANGES", "VELOCITY_COMMAND_TOPIC", "VelocityCommander",
           "resolve_ranges", "stick_command"]

def stick_command(axes: Sequence[float], bindings: JoyBindings, ranges: np.ndarray,
                  out: np.ndarray) -> None:
    """[vx, vy, yaw_rate] of a Joy's ``axes`` into ``out`` (a missing axis reads 0)."""
    dead = bindings.velocity_deadzone
    for i, (axis, sign) in enumerate(zip(bindings.velocity_axes, bindings.velocity_signs,
                                         strict=True)):
        a = float(axes[axis]) * sign if 0 <= axis < len(axes) else 0.0
        a = max(-1.0, min(1.0, a))
        magnitude = (abs(a) - dead) / (1.0 - dead) if abs(a) > dead else 0.0
        low, high = ranges[i]
        out[i] = magnitude * high if a > 0 else magnitude * low if a < 0 else 0.0
    np.clip(out, ranges[:, 0], ranges[:, 1], out=out)


class VelocityCommander:
    """Owns the velocity command; called from the mode manager in the control thread."""

    def __init__(self, bindings: JoyBindings, ranges: np.ndarray, bus: Bus,
                 now: Callable[[], float]) -> None:
        self.bindings = bindings
        self.ranges = np.asarray(ranges, dtype=float).reshape(3, 2)
        self.now = now
        self.command = np.zeros(3)
        """The current command [vx, vy, yaw_rate], clamped."""
        self.rejected = 0
        """Requests dropped because a value was not a finite number."""
        self._requests: RealtimeBuffer[object] = RealtimeBuffer()
        self._last_request: object | None = None
        self._stick = np.full(3, np.nan)
        self._scratch = np.zeros(3)
        self._sub = bus.subscribe(CMD_VEL_TOPIC, self._requests.write, reliable(1))
        self._pub = bus.publisher(VELOCITY_COMMAND_TOPIC, reliable(1))

    def close(self) -> None:
        """Stop taking requests."""
        self._sub.close()

    def take_requests(self, apply: bool = True) -> bool:
        """Apply the newest ``/cmd_vel`` request since the last call; True if one was.

        With ``apply`` false (a fault) the request is consumed and dropped, so it does not
        come back when the fault clears.
        """
        msg = self._requests.read()
        if msg is None or msg is self._last_request:
            return False
        self._last_request = msg
        if not apply:
            return False
        values = request_values(msg)
        if values is None:
            self.rejected += 1
            return False
        self.set(values)
        return True

    def on_joy(self, axes: Sequence[float]) -> None:
        """A gamepad sample: its stick command counts when it differs from the last one."""
        stick_command(axes, self.bindings, self.ranges, self._scratch)
        if np.array_equal(self._scratch, self._stick):
            return
        self._stick[:] = self._scratch
        self.set(self._scratch)

    def set(self, values: Sequence[float] | np.ndarray) -> None:
        """Command ``values`` (clamped to the ranges); published at once if it changed."""
        new = np.clip(np.asarray(values, dtype=float), self.ranges[:, 0], self.ranges[:, 1])
        if not np.array_equal(new, self.command):
            self.command[:] = new
            self.publish()

    def zero(self) -> None:
        """Stop: the command is zero until told again (whatever the ranges)."""
        if self.command.any():
            self.command[:] = 0.0
            self.publish()

    def publish(self) -> None:
        """Publish the current command on ``/velocity_command``."""
        c = self.command
        self._pub.publish(Twist(Header(self.now()), np.array([c[0], c[1], 0.0]),
                                np.array([0.0, 0.0, c[2]])))
