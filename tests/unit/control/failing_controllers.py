"""Test controllers that fail on purpose, like ros2_control's ``test_controller_failed_activate``.

Every controller here records the hooks it sees, in order, in its own ``calls`` list and in
the module-wide :data:`JOURNAL` (``(controller name, hook)``), so a test can check the order
the manager called hooks across controllers. ``conftest.py`` empties the journal before
every test.

:class:`RecordingController` is the well-behaved one: it claims ``interfaces`` of ``joints``
and writes ``value`` to every claimed cell each cycle. Each subclass breaks exactly one hook,
either by returning ``ReturnType.ERROR`` or by raising :class:`ControllerExploded`.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import BaseModel, Field

from bar.control import (
    COMMAND_INTERFACES,
    ControllerContext,
    ControllerInterface,
    ControllerRegistry,
    ReturnType,
    interface_name,
)
from bar.controllers.params import ControllerParams

JOURNAL: list[tuple[str, str]] = []
"""(controller name, hook) for every hook call of every test controller, in call order."""

Interface = Literal["position", "velocity", "effort", "stiffness", "damping"]


class ControllerExploded(RuntimeError):
    """What the raising test controllers raise."""


class RecordingParams(ControllerParams):
    """Parameters of ``test/Recording`` and of every failing controller."""

    value: float = Field(default=1.0, description="Written to every claimed command cell.")
    interfaces: list[Interface] = Field(
        default_factory=lambda: list(COMMAND_INTERFACES),
        description="Which command interfaces of each joint to claim.",
    )
    fail_after: int = Field(
        default=0, ge=0, description="Failing update(): this many cycles succeed first."
    )


class RecordingController(ControllerInterface):
    """Claims ``interfaces`` of ``joints``; writes ``value`` there every cycle; records hooks."""

    Params = RecordingParams
    params: RecordingParams

    def __init__(self, params: BaseModel, context: ControllerContext) -> None:
        super().__init__(params, context)
        self.calls: list[str] = []
        self.updates = 0
        self.columns = [COMMAND_INTERFACES.index(i) for i in self.params.interfaces]
        self.state_seen_at_activate: np.ndarray | None = None

    def record(self, hook: str) -> None:
        """Note that ``hook`` ran."""
        self.calls.append(hook)
        JOURNAL.append((self.name, hook))

    def command_interface_configuration(self) -> list[str]:
        return [interface_name(j, i) for j in self.params.joints for i in self.params.interfaces]

    def on_configure(self) -> ReturnType:
        self.record("on_configure")
        return ReturnType.OK

    def on_activate(self) -> ReturnType:
        self.record("on_activate")
        self.state_seen_at_activate = self.state.copy()
        return ReturnType.OK

    def on_deactivate(self) -> ReturnType:
        self.record("on_deactivate")
        return ReturnType.OK

    def on_cleanup(self) -> ReturnType:
        self.record("on_cleanup")
        return ReturnType.OK

    def write_value(self) -> None:
        """Write ``value`` to every claimed column."""
        self.command[:, self.columns] = self.params.value

    def update(self, time: float, period: float) -> ReturnType:
        self.record("update")
        self.updates += 1
        self.write_value()
        return ReturnType.OK


class FailedConfigureController(RecordingController):
    """``on_configure`` returns ERROR."""

    def on_configure(self) -> ReturnType:
        self.record("on_configure")
        return ReturnType.ERROR


class RaisingConfigureController(RecordingController):
    """``on_configure`` raises."""

    def on_configure(self) -> ReturnType:
        self.record("on_configure")
        raise ControllerExploded("configure exploded")


class FailedActivateController(RecordingController):
    """``on_activate`` scribbles NaN into its loan, then returns ERROR."""

    def on_activate(self) -> ReturnType:
        self.record("on_activate")
        self.command[:] = np.nan
        return ReturnType.ERROR


class RaisingActivateController(RecordingController):
    """``on_activate`` scribbles NaN into its loan, then raises."""

    def on_activate(self) -> ReturnType:
        self.record("on_activate")
        self.command[:] = np.nan
        raise ControllerExploded("activate exploded")


class FailingUpdateController(RecordingController):
    """``update`` succeeds ``fail_after`` times, then writes NaN and returns ERROR every cycle."""

    def update(self, time: float, period: float) -> ReturnType:
        self.record("update")
        self.updates += 1
        if self.updates > self.params.fail_after:
            self.command[:] = np.nan
            return ReturnType.ERROR
        self.write_value()
        return ReturnType.OK


class RaisingUpdateController(RecordingController):
    """``update`` succeeds ``fail_after`` times, then writes inf and raises every cycle."""

    def update(self, time: float, period: float) -> ReturnType:
        self.record("update")
        self.updates += 1
        if self.updates > self.params.fail_after:
            self.command[:] = np.inf
            raise ControllerExploded("update exploded")
        self.write_value()
        return ReturnType.OK


class NoneReturningUpdateController(RecordingController):
    """``update`` forgets to return a ReturnType (returns None)."""

    def update(self, time: float, period: float) -> ReturnType:
        self.record("update")
        self.write_value()
        return None  # type: ignore[return-value]


class RaisingDeactivateController(RecordingController):
    """``on_deactivate`` raises."""

    def on_deactivate(self) -> ReturnType:
        self.record("on_deactivate")
        raise ControllerExploded("deactivate exploded")


class FailedCleanupController(RecordingController):
    """``on_cleanup`` returns ERROR."""

    def on_cleanup(self) -> ReturnType:
        self.record("on_cleanup")
        return ReturnType.ERROR


class RaisingInitController(RecordingController):
    """The constructor raises (ros2_control's failing ``on_init``)."""

    def __init__(self, params: BaseModel, context: ControllerContext) -> None:
        raise ControllerExploded("init exploded")


class RaisingClaimController(RecordingController):
    """``command_interface_configuration`` raises."""

    def command_interface_configuration(self) -> list[str]:
        raise ControllerExploded("claim exploded")


BadValue = Literal["nan", "inf", "-inf", "huge", "-huge"]
BAD_VALUES: dict[str, float] = {
    "nan": float("nan"),
    "inf": float("inf"),
    "-inf": float("-inf"),
    "huge": 1e300,
    "-huge": -1e300,
}


class GarbageParams(RecordingParams):
    """Parameters of ``test/Garbage``: where to write which bad value."""

    bad: BadValue = Field(default="nan", description="The value written to the bad cells.")
    bad_joints: list[str] = Field(default_factory=list, description="Rows to corrupt.")
    bad_interfaces: list[Interface] = Field(
        default_factory=lambda: ["position"], description="Columns to corrupt."
    )


class GarbageController(RecordingController):
    """Returns OK but writes NaN, inf or huge values into some claimed cells."""

    Params = GarbageParams
    params: GarbageParams

    def update(self, time: float, period: float) -> ReturnType:
        self.record("update")
        self.updates += 1
        self.write_value()
        joints = list(self.params.joints)
        for j in self.params.bad_joints:
            for i in self.params.bad_interfaces:
                self.command[joints.index(j), COMMAND_INTERFACES.index(i)] = BAD_VALUES[
                    self.params.bad
                ]
        return ReturnType.OK


TEST_CONTROLLERS: dict[str, type[ControllerInterface]] = {
    "test/Recording": RecordingController,
    "test/FailedConfigure": FailedConfigureController,
    "test/RaisingConfigure": RaisingConfigureController,
    "test/FailedActivate": FailedActivateController,
    "test/RaisingActivate": RaisingActivateController,
    "test/FailingUpdate": FailingUpdateController,
    "test/RaisingUpdate": RaisingUpdateController,
    "test/NoneReturningUpdate": NoneReturningUpdateController,
    "test/RaisingDeactivate": RaisingDeactivateController,
    "test/FailedCleanup": FailedCleanupController,
    "test/RaisingInit": RaisingInitController,
    "test/RaisingClaim": RaisingClaimController,
    "test/Garbage": GarbageController,
}


def register_test_controllers(registry: ControllerRegistry) -> None:
    """Add every test controller to ``registry`` under ``test/<Name>``."""
    for name, cls in TEST_CONTROLLERS.items():
        registry.register(name, cls)
