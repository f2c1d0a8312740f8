
"""The ``safety:`` section of the robot file: what the safety monitor checks."""

from __future__ import annotations

from pydantic import Field

from bar.spec import StrictSpec


class SafetySpec(StrictSpec):
    """Limits the safety monitor enforces on measured state (joint limits come from ``robot``)."""


    position_margin: float = Field(
        default=0.1, ge=0, description="How far (rad) past its limits a joint may be measured."
    )
    velocity_factor: float = Field(
        default=1.0, gt=0, description="Fault when |dq| > velocity_limit × this."
    )
    effort_factor: float = Field(
        default=1.0, gt=0, description="Fault when |tau| > effort_limit × this."
    )
    max_tilt: float | None = Field(
        default=0.8, gt=0, description="Largest base tilt (rad) from the IMU; null = unchecked."
    )
    state_timeout_ms: float = Field(
        default=50.0, gt=0, description="A joint whose state is older than this is stale."
    )
    motor_faults: bool = Field(default=True, description="Whether motor fault flags are faults.")
    publish_rate_hz: float = Field(
        default=10.0, gt=0, description="/safety_status rate while nothing changes."
    )
