"""The safety monitor and its configuration."""

from bar.safety.monitor import SAFETY_TOPIC, SafetyMonitor, tilt_from_quaternion
from bar.safety.spec import SafetySpec

__all__ = ["SAFETY_TOPIC", "SafetyMonitor", "SafetySpec", "tilt_from_quaternion"]
