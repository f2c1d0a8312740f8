"""Running a robot: clocks, stack assembly, the control loop."""

from bar.runtime.clock import Clock, SimClock, WallClock
from bar.runtime.loop import ControlLoop
from bar.runtime.stack import Stack, StackError, activate_startup_controllers, build_stack

__all__ = [
    "Clock",
    "ControlLoop",
    "SimClock",
    "Stack",
    "StackError",
    "WallClock",
    "activate_startup_controllers",
    "build_stack",
]
