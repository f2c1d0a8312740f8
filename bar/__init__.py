"""bar: a statechart-driven, declarative controller framework for MIT-mode humanoid robots.

The public API: load a robot file, build its stack, tick it.

The names below are imported on first use (PEP 562), so ``import bar`` itself is cheap:
the ``bar`` command installs its signal handlers before anything heavy is imported, and a
Ctrl-C during that import still ends with exit status 130 and no traceback.
"""

from __future__ import annotations

import importlib

from bar.version import __version__

TYPE_CHECKING = False  # not typing's: importing typing costs ~10 ms before the handlers
if TYPE_CHECKING:
    from typing import Any

    from bar.config import LoadedConfig, check_file, load_config
    from bar.control import ControllerInterface, ControllerManager, ReturnType, Strictness
    from bar.errors import BarError, ConfigError, HardwareError, Location, Problem
    from bar.runtime import ControlLoop, Stack, build_stack


_HOME = {
    "LoadedConfig": "bar.config",
    "check_file": "bar.config",
    "load_config": "bar.config",
    "ControllerInterface": "bar.control",
    "ControllerManager": "bar.control",
    "ReturnType": "bar.control",
    "Strictness": "bar.control",
    "BarError": "bar.errors",
    "ConfigError": "bar.errors",
    "HardwareError": "bar.errors",
    "Location": "bar.errors",
    "Problem": "bar.errors",
    "ControlLoop": "bar.runtime",
    "Stack": "bar.runtime",
    "build_stack": "bar.runtime",
}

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


def __getattr__(name: str) -> Any:
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module 'bar' has no attribute {name!r}")
    value = getattr(importlib.import_module(home), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
