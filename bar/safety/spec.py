
"""The ``safety:`` section of the robot file: what the safety monitor checks."""

from __future__ import annotations

from pydantic import Field

from bar.spec import StrictSpec


class SafetySpec(StrictSpec):
    """Limits the safety monitor enforces on measured state (joint limits come from ``robot``)."""

    position_margin: float = Field(
        default=0.1, ge=0, le=1,
        description="How far (rad, [0, 1]) past its limits a joint may be measured.",
    )
    velocity_factor: float = Field(
        default=1.0, gt=0, le=10,
        description="Fault when |dq| > velocity_limit × this; (0, 10].",
    )
    effort_factor: float = Field(
        default=1.0, gt=0, le=10,
        description="Fault when |tau| > effort_limit × this; (0, 10].",
    )
    max_tilt: float | None = Field(
        default=0.8, gt=0, le=3.15,
        description="Largest base tilt (rad, (0, π]) from the IMU; null = unchecked.",
    )
    state_timeout_ms: float = Field(
        default=50.0, ge=0.1, le=1000,
        description="A joint whose state is older than this (ms, [0.1, 1000]) is stale.",
    )
    motor_faults: bool = Field(default=True, description="Whether motor fault flags are faults.")
    publish_rate_hz: float = Field(
        default=10.0, ge=0.1, le=1000,
        description="/safety_status rate while nothing changes, Hz, [0.1, 1000].",
    )
