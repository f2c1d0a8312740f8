"""``bar/StandbyController``: move smoothly through a pose sequence, then hold.

Segment 0 goes linearly from the position captured at activation to ``pose_segment_0``
over ``segment_durations[0]``; segment i from ``pose_segment_<i-1>`` to ``pose_segment_<i>``
over ``segment_durations[i]``. Stiffness and damping ramp linearly from 0 to
``target_stiffness``/``target_damping`` during the first segment, so activation never
snaps; after the last segment the last pose is held at the target gains. Velocity and
feed-forward effort are written as 0.

``~/state`` (StandbyState, transient-local) is published at activation (unfinished), on
every segment change, on finishing, and at ``state_publish_rate`` in between.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
from pydantic import Field, model_validator

from bar.control import DAMPING, POSITION, STIFFNESS, ControllerKind, ReturnType
from bar.controllers.mode_controller import ModeController
from bar.controllers.params import ControllerParams
from bar.fast_numpy import copyto
from bar.msgs import Header, StandbyState
from bar.topics import CONTROLLER_STATE

POSE_KEY = re.compile(r"^pose_segment_(0|[1-9][0-9]*)$")
"""``pose_segment_<i>`` with i in canonical decimal: ``pose_segment_01`` is an unknown key."""


class StandbyParams(ControllerParams):
    """Parameters of ``bar/StandbyController``.

    Besides the fields below it takes one ``pose_segment_<i>`` parameter (a per-joint
    position vector, rad) for every i in [0, len(segment_durations)).
    """

    per_joint = ("target_stiffness", "target_damping")
    stiffness_fields = ("target_stiffness",)
    damping_fields = ("target_damping",)

    target_stiffness: list[float] = Field(description="Per-joint target K_p (N m/rad).")
    target_damping: list[float] = Field(description="Per-joint target K_d (N m s/rad).")
    segment_durations: list[float] = Field(
        min_length=1,
        description="Seconds per pose segment (> 0 each); its length is the segment count.",
    )
    state_publish_rate: float = Field(
        default=50.0, gt=0.0, le=1000,
        description="bar: rate (Hz, (0, 1000]) of ~/state between segment changes.",
    )
    pose_segments: dict[int, list[float]] = Field(
        default_factory=dict, exclude=True, description="pose_segment_<i>, gathered by index."
    )

    @model_validator(mode="before")
    @classmethod
    def _gather_pose_segments(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        if "pose_segments" in data:
            raise ValueError(
                "pose_segments is not a parameter; write one pose_segment_<i> per segment"
            )
        data = dict(data)
        poses: dict[int, Any] = {}
        for key in [k for k in data if isinstance(k, str) and POSE_KEY.match(k)]:
            poses[int(POSE_KEY.match(key).group(1))] = data.pop(key)  # type: ignore[union-attr]
        data["pose_segments"] = poses
        return data

    @classmethod
    def source_path(cls, loc: tuple[int | str, ...]) -> tuple[int | str, ...]:
        if len(loc) >= 2 and loc[0] == "pose_segments":
            return (f"pose_segment_{loc[1]}", *loc[2:])
        return loc

    def issues(self) -> list[tuple[str, str]]:
        out = super().issues()
        count = len(self.segment_durations)
        for i, d in enumerate(self.segment_durations):
            if not d > 0:
                out.append(("segment_durations", f"segment_durations[{i}] is {d}; must be > 0"))
        for i in range(count):
            if i not in self.pose_segments:
                out.append(
                    (f"pose_segment_{i}",
                     f"pose_segment_{i} is missing: segment_durations has {count} segments")
                )
        for i in sorted(self.pose_segments):
            if i >= count:
                out.append(
                    (f"pose_segment_{i}",
                     f"pose_segment_{i} has no segment: segment_durations has {count} "
                     f"(indices 0..{count - 1})")
                )
        for key in ("target_stiffness", "target_damping"):
            if any(v < 0 for v in getattr(self, key)):
                out.append((key, f"{key} values must be >= 0"))
        return out

    def vectors(self) -> dict[str, list[float]]:
        out = super().vectors()
        out.update({f"pose_segment_{i}": v for i, v in sorted(self.pose_segments.items())})
        return out

    def poses(self) -> dict[str, list[float]]:
        return {f"pose_segment_{i}": v for i, v in sorted(self.pose_segments.items())}


class StandbyController(ModeController):
    """Plays the pose sequence with ramped gains and reports progress on ``~/state``."""

    Params = StandbyParams
    kind = ControllerKind.STANDBY
    params: StandbyParams

    def on_configure(self) -> ReturnType:
        p = self.params
        n = len(p.joints)
        self.poses = np.array([p.pose_segments[i] for i in range(len(p.segment_durations))])
        self.durations = np.asarray(p.segment_durations, dtype=float)
        self.ends = np.cumsum(self.durations)
        self.starts = self.ends - self.durations
        self.total = float(self.ends[-1])
        self.target_stiffness = np.asarray(p.target_stiffness, dtype=float)
        self.target_damping = np.asarray(p.target_damping, dtype=float)
        self.captured_position = np.zeros(n)
        self._publish_every = 1.0 / p.state_publish_rate
        self._state_pub = self.context.bus.publisher(
            self.context.topic(CONTROLLER_STATE.private), CONTROLLER_STATE.qos)
        self._reset()
        self._publish(0.0)
        return ReturnType.OK

    def _reset(self) -> None:
        self._t0: float | None = None
        self.segment = 0
        self.progress = 0.0
        self.is_finished = False
        self._next_publish = 0.0

    def on_activate(self) -> ReturnType:
        self.captured_position[:] = self.state[:, POSITION]
        # Velocity and effort stay 0 for the whole activation; write them once and keep
        # views of the three columns update() writes.
        self.command.fill(0.0)
        self._position = self.command[:, POSITION]
        self._ramp = np.zeros(())
        self._stiffness = self.command[:, STIFFNESS]
        self._damping = self.command[:, DAMPING]
        self._hold = np.zeros_like(self.command)
        self._ends = self.ends.tolist()
        self._starts = self.starts.tolist()
        self._durations = self.durations.tolist()
        self._reset()
        self._publish(self.context.now())
        return ReturnType.OK

    def _publish(self, stamp: float) -> None:
        self._state_pub.publish(
            StandbyState(Header(stamp), self.is_finished, self.segment, self.progress)
        )

    def update(self, time: float, period: float) -> ReturnType:
        if self.is_finished:
            # Holding the last pose at full gains: the whole command at once, rewritten
            # every tick as the damping controller does (one call, not three).
            copyto(self.command, self._hold)
            if time >= self._next_publish:
                self._next_publish = time + self._publish_every
                self._publish(time)
            return ReturnType.OK
        if self._t0 is None:
            self._t0 = time
        elapsed = time - self._t0
        changed = False
        ends = self._ends
        while self.segment < len(ends) - 1 and elapsed >= ends[self.segment]:
            self.segment += 1
            changed = True
        position = self._position
        if elapsed >= self.total:
            copyto(position, self.poses[-1])
            changed |= not self.is_finished
            self.is_finished = True
        else:
            seg = self.segment
            start = self.captured_position if seg == 0 else self.poses[seg - 1]
            alpha = (elapsed - self._starts[seg]) / self._durations[seg]
            np.subtract(self.poses[seg], start, out=position)
            position *= alpha
            position += start
        first = self._durations[0]
        # The ramp as a 0-d array: numpy converts a Python float on every call (~0.6 µs).
        self._ramp[()] = elapsed / first if elapsed < first else 1.0
        np.multiply(self.target_stiffness, self._ramp, out=self._stiffness)
        np.multiply(self.target_damping, self._ramp, out=self._damping)
        self.progress = elapsed / self.total if elapsed < self.total else 1.0
        if self.is_finished:
            self._hold = self.command.copy()  # the last pose, zero velocity and effort, gains
        if changed or time >= self._next_publish:
            self._next_publish = time + self._publish_every
            self._publish(time)
        return ReturnType.OK
