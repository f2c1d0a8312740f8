"""PolicyMetadata: what an ONNX policy says about itself, stored in its ``metadata_props``.

The schema is stored as one JSON document under the versioned key :data:`METADATA_KEY`
(``bar.policy.v1``). It names the joints in *action order* (which may differ from the
robot's order: actions are mapped by name), the default joint position, the action scale,
the MIT gains, ``policy_dt``, the observation terms in the order they are packed, and the
action terms. Every vector has one value per joint and every value is finite; a mismatch
is reported naming both sides ("default_joint_position has 22 values; joint_names has
23"). :mod:`bar.policy.readers` reads this key and the conventions of other exporters.
"""

from __future__ import annotations

import json
import math
from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from bar.spec import StrictSpec

METADATA_KEY = "bar.policy.v1"
"""The ``metadata_props`` key holding :class:`PolicyMetadata` as JSON."""
METADATA_KEY_PREFIX = "bar.policy.v"
SCHEMA_VERSION = 1


class ObservationTermSpec(StrictSpec):
    """One observation term, packed as ``history`` blocks of ``size`` values, oldest first.

    Each value is computed, clipped to ``clip``, then multiplied by ``scale`` (the order
    IsaacLab and mjlab use).
    """

    name: str = Field(min_length=1, description="Registered term name, e.g. joint_position.")
    size: int | None = Field(
        default=None, ge=1, description="Values per step; default: the term's natural size."
    )
    scale: float | list[float] = Field(
        default=1.0, description="Multiplier, one for all values or one per value."
    )
    clip: float | tuple[float, float] | None = Field(
        default=None, description="Symmetric bound c (→ [-c, c]) or [low, high]; none: no clip."
    )
    history: int = Field(default=1, ge=1, description="Steps kept, oldest first.")
    params: dict[str, Any] = Field(default_factory=dict, description="Term-specific settings.")

    @field_validator("clip")
    @classmethod
    def _clip_ordered(
        cls, clip: float | tuple[float, float] | None
    ) -> float | tuple[float, float] | None:
        if isinstance(clip, tuple):
            if not clip[0] < clip[1]:
                raise ValueError(f"clip [{clip[0]}, {clip[1]}] must have low < high")
        elif clip is not None and clip <= 0:
            raise ValueError(f"clip {clip} must be > 0 (a symmetric bound)")
        return clip

    def clip_bounds(self) -> tuple[float, float]:
        """(low, high); infinite when there is no clip."""
        if self.clip is None:
            return (-math.inf, math.inf)
        if isinstance(self.clip, tuple):
            return self.clip
        return (-self.clip, self.clip)


class ActionTermSpec(StrictSpec):
    """One action term. This version knows one kind: joint position targets."""

    name: Literal["joint_position"] = Field(
        default="joint_position",
        description="joint_position: position = default_joint_position + action_scale · a.",
    )
    size: int | None = Field(default=None, ge=1, description="Default: every joint.")


class PolicyMetadata(StrictSpec):
    """A policy's self-description (schema version 1)."""

    schema_version: Literal[1] = 1
    joint_names: list[str] = Field(min_length=1, description="Joints in action order.")
    default_joint_position: list[float] = Field(description="q_default (rad), action order.")
    action_scale: list[float] = Field(description="Per-joint scale (rad per action unit).")
    stiffness: list[float] = Field(description="Per-joint K_p (N m/rad).")
    damping: list[float] = Field(description="Per-joint K_d (N m s/rad).")
    policy_dt: float = Field(gt=0, description="Seconds between two inferences.")
    action_offset: list[float] | None = Field(
        default=None,
        description="position = action_offset + action_scale · a; default: "
                    "default_joint_position (unitree's JointPositionAction.offset).",
    )
    action_clip: list[tuple[float, float] | None] | None = Field(
        default=None,
        description="Per-joint [low, high] (rad) the position target is clamped to after "
                    "scale and offset, as mjlab/IsaacLab's JointPositionAction.clip clamps the "
                    "processed action; null for a joint: not clipped; null: no clip.",
    )
    command_ranges: dict[str, tuple[float, float]] = Field(
        default_factory=dict,
        description="Training ranges of the velocity command: lin_vel_x, lin_vel_y, "
                    "ang_vel_z (low, high); the joystick scales its sticks to them.",
    )
    observations: list[ObservationTermSpec] = Field(
        default_factory=list, description="Observation terms in packing order."
    )
    actions: list[ActionTermSpec] = Field(
        default_factory=lambda: [ActionTermSpec()], description="Action terms, in order."
    )
    description: str = Field(default="", description="Free text (what it is, where from).")

    @model_validator(mode="after")
    def _consistent(self) -> PolicyMetadata:
        problems = self.issues()
        if problems:
            raise ValueError("; ".join(problems))
        return self

    def issues(self) -> list[str]:
        """Internal inconsistencies, in words (empty when consistent)."""
        out: list[str] = []
        n = len(self.joint_names)
        seen: set[str] = set()
        for name in self.joint_names:
            if name in seen:
                out.append(f"joint_names lists {name!r} twice")
            seen.add(name)
        for key in ("default_joint_position", "action_scale", "stiffness", "damping",
                    "action_offset", "action_clip"):
            values = getattr(self, key)
            if values is not None and len(values) != n:
                out.append(f"{key} has {len(values)} values; joint_names has {n}")
        for key in ("stiffness", "damping"):
            if any(v < 0 for v in getattr(self, key)):
                out.append(f"{key} values must be >= 0")
        sizes = [a.size if a.size is not None else n for a in self.actions]
        if sum(sizes) != n:
            out.append(f"action terms add up to {sum(sizes)} values; joint_names has {n}")
        for i, bounds in enumerate(self.action_clip or []):
            if bounds is not None and not bounds[0] < bounds[1]:
                out.append(f"action_clip[{i}] [{bounds[0]}, {bounds[1]}] must have low < high")
        for key, (low, high) in self.command_ranges.items():
            if not low <= high:
                out.append(f"command_ranges.{key} [{low}, {high}] must have low <= high")
        if len(self.actions) != 1:
            out.append("this version of bar maps exactly one joint_position action term")
        return out

    @property
    def offset(self) -> list[float]:
        """The action offset: ``action_offset``, else ``default_joint_position``."""
        return self.action_offset if self.action_offset is not None \
            else self.default_joint_position

    @property
    def action_dim(self) -> int:
        """Values the policy outputs per step."""
        return len(self.joint_names)

    def to_json(self) -> str:
        """The JSON stored under :data:`METADATA_KEY`."""
        return json.dumps(self.model_dump(mode="json"), separators=(",", ":"))

    @classmethod
    def from_json(cls, text: str) -> PolicyMetadata:
        """Parse the stored JSON (raises ``ValueError`` or pydantic's ValidationError)."""
        return cls.model_validate(json.loads(text))
