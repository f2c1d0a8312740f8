"""bar: a statechart-driven, declarative controller framework for MIT-mode humanoid robots.

The public API: load a robot file, build its stack, tick it.
"""

from bar.config import LoadedConfig, check_file, load_config
from bar.control import ControllerInterface, ControllerManager, ReturnType, Strictness
from bar.errors import BarError, ConfigError, HardwareError, Location, Problem
from bar.runtime import ControlLoop, Stack, build_stack

__version__ = "0.1.0"

__all__ = [
    "BarError",
    "ConfigError",
    "ControlLoop",
    "ControllerInterface",
    "ControllerManager",
    "HardwareError",
    "LoadedConfig",
    "Location",
    "Problem",
    "ReturnType",
    "Stack",
    "Strictness",
    "__version__",
    "build_stack",
    "check_file",
    "load_config",
]
