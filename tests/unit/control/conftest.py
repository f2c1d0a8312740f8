"""Fixtures for the control core.

``cm`` is a real :class:`~bar.control.ControllerManager` for the robot of ``control_rig.py``
whose registry holds bar's own controllers plus the deliberately failing ones of
``failing_controllers.py`` (as ``test/<Name>``); ``clock.t`` is its clock.
"""

from __future__ import annotations

import failing_controllers
import pytest
from control_rig import LIMITS, UPDATE_RATE, Clock
from failing_controllers import register_test_controllers

from bar.control import ControllerManager, ControllerRegistry
from bar.controllers import default_registry
from bar.transport import Bus


@pytest.fixture(autouse=True)
def _empty_journal() -> None:
    failing_controllers.JOURNAL.clear()


@pytest.fixture
def registry() -> ControllerRegistry:
    reg = default_registry()
    register_test_controllers(reg)
    return reg


@pytest.fixture
def clock() -> Clock:
    return Clock()


@pytest.fixture
def bus() -> Bus:
    return Bus()


@pytest.fixture
def cm(registry: ControllerRegistry, clock: Clock, bus: Bus) -> ControllerManager:
    return ControllerManager(LIMITS, UPDATE_RATE, bus, clock.now, registry)
