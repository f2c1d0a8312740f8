"""The safety monitor and its configuration."""

from bar.safety.monitor import SafetyMonitor, tilt_from_quaternion
from bar.safety.spec import SafetySpec

__all__ = ["SafetyMonitor", "SafetySpec", "tilt_from_quaternion"]
