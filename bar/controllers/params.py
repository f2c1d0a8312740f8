"""What every controller's parameter model shares: ``joints`` and per-joint vector checks.

Checks that relate one parameter to another ("pose_segment_1 has 10 values; joints has 12")
live in :meth:`ControllerParams.issues`, keyed by parameter name, so the same code rejects
a bad model built in Python and lets the config loader point at the exact YAML line.
"""

from __future__ import annotations

from typing import Any, ClassVar

from pydantic import Field, ValidationInfo, model_validator

from bar.spec import StrictSpec

DEFER_CHECKS = "defer_checks"
"""Validation-context key: collect cross-parameter issues instead of raising them."""


class ControllerParams(StrictSpec):
    """Base of every controller's parameters."""


    per_joint: ClassVar[tuple[str, ...]] = ()
    """Fields that must hold one value per joint."""
    per_joint_or_empty: ClassVar[tuple[str, ...]] = ()
    """Fields that hold one value per joint, or none at all."""
    pose_fields: ClassVar[tuple[str, ...]] = ()
    """Fields that are joint positions and must lie inside the joint limits."""
    stiffness_fields: ClassVar[tuple[str, ...]] = ()
    """Per-joint K_p vectors, checked against the robot's stiffness limits."""
    damping_fields: ClassVar[tuple[str, ...]] = ()
    """Per-joint K_d vectors, checked against the robot's damping limits."""

    joints: list[str] = Field(
        min_length=1, description="Required. Joint names to claim (must match the robot)."
    )

    def issues(self) -> list[tuple[str, str]]:
        """Cross-parameter problems as (parameter, message); empty when consistent."""
        out: list[tuple[str, str]] = []
        seen: set[str] = set()
        for joint in self.joints:
            if joint in seen:
                out.append(("joints", f"joint {joint!r} is listed twice"))
            seen.add(joint)
        n = len(self.joints)
        for key, values in self.vectors().items():
            if key in self.per_joint_or_empty and not values:
                continue
            if len(values) != n:
                out.append((key, f"{key} has {len(values)} values; joints has {n}"))
        return out

    @classmethod
    def source_path(cls, loc: tuple[int | str, ...]) -> tuple[int | str, ...]:
        """Map a validation error's location back to the parameter names the user wrote."""
        return loc

    def vectors(self) -> dict[str, list[float]]:
        """Every per-joint vector parameter by name."""
        return {k: getattr(self, k) for k in (*self.per_joint, *self.per_joint_or_empty)}

    def poses(self) -> dict[str, list[float]]:
        """Every parameter that is a joint-position vector, by name."""
        return {k: self.vectors()[k] for k in self.pose_fields}

    @model_validator(mode="after")
    def _check_consistency(self, info: ValidationInfo) -> Any:
        context = info.context or {}
        if not context.get(DEFER_CHECKS):
            problems = self.issues()
            if problems:
                raise ValueError("; ".join(message for _, message in problems))
        return self
