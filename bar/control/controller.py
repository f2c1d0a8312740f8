"""The controller interface: lifecycle hooks and ``update()``, as in ros2_control.

A controller is constructed by the controller manager with its validated parameters and a
:class:`ControllerContext`. It declares the interfaces it claims; while it is active, the
manager hands it ``self.command`` (rows = its joints, columns = ``COMMAND_INTERFACES``) and
``self.state`` (columns = ``STATE_INTERFACES``). ``update()`` writes ``self.command`` in
place and returns a :class:`ReturnType`; it must not allocate or log on the normal path.
"""

from __future__ import annotations

import enum
import logging
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel

from bar.control.interfaces import all_state_interfaces
from bar.transport import Bus


class ReturnType(enum.Enum):
    """Result of a lifecycle hook or of ``update()``."""

    OK = "ok"
    ERROR = "error"


class ControllerKind(enum.Enum):
    """What a controller does to the joints it claims, declared by its class.

    The validator and the supervisor judge a controller by its kind, never by its type
    name, so a third-party controller is judged like a built-in one.
    """

    SOFT = "soft"
    """No stiffness: zero torque, or pure damping. Safe to leave running unattended."""
    STIFF = "stiff"
    """Commands stiffness (K_p > 0) toward some target."""
    POLICY = "policy"
    """Stiff, and driven by a learned policy; entered only from a finished standby."""
    STANDBY = "standby"
    """Stiff: ramps the gains up and moves to a ready pose; says when it has finished."""
    BROADCASTER = "broadcaster"
    """Claims no command interface; only reads and publishes state."""

    @property
    def is_stiff(self) -> bool:
        """Whether it can command stiffness (STIFF, POLICY and STANDBY all do)."""
        return self in (ControllerKind.STIFF, ControllerKind.POLICY, ControllerKind.STANDBY)

    @property
    def is_soft(self) -> bool:
        """Whether it commands no stiffness on the joints it claims."""
        return self is ControllerKind.SOFT

    @property
    def claims_commands(self) -> bool:
        """Whether it is a *mode* controller (claims command interfaces)."""
        return self is not ControllerKind.BROADCASTER


class LifecycleState(enum.Enum):
    """Where a controller is in its lifecycle."""

    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ACTIVE = "active"
    FINALIZED = "finalized"


@dataclass(frozen=True, slots=True)
class ControllerContext:
    """What the manager gives every controller: its name, the bus, the clock and the rate."""

    name: str
    bus: Bus
    now: Callable[[], float]
    """The control loop's clock (seconds; simulated or wall)."""
    update_rate: float
    """Control loop rate, Hz."""
    robot_joints: tuple[str, ...]
    base_dir: Path | None = None
    """The robot file's directory: controller files (policies) are relative to it."""

    def topic(self, name: str) -> str:
        """Resolve ``~/x`` to ``/<controller name>/x`` (the node's private namespace)."""
        if name.startswith("~/"):
            return f"/{self.name}/{name[2:]}"
        return name


class ControllerInterface(ABC):
    """Base class of every controller. Subclasses set ``Params`` to their pydantic model."""

    Params: ClassVar[type[BaseModel]]

    def __init__(self, params: BaseModel, context: ControllerContext) -> None:
        self.params = params
        self.context = context
        self.name = context.name
        self.log = logging.getLogger(f"bar.controller.{context.name}")
        self.lifecycle_state = LifecycleState.UNCONFIGURED
        # Loaned by the manager while active; empty until then.
        self.command: NDArray[np.float64] = np.zeros((0, 5))
        self.state: NDArray[np.float64] = np.zeros((0, 3))

    @abstractmethod
    def command_interface_configuration(self) -> list[str]:
        """The command interfaces this controller claims, as ``<joint>/<interface>``."""

    def state_interface_configuration(self) -> list[str]:
        """The state interfaces it reads; by default all three of each of its joints."""
        joints = getattr(self.params, "joints", [])
        return all_state_interfaces(joints)

    def on_configure(self) -> ReturnType:
        """Allocate, subscribe, load files. Never called on the real-time path."""
        return ReturnType.OK

    def on_activate(self) -> ReturnType:
        """Prepare to run; ``self.state`` already holds the latest measured state."""
        return ReturnType.OK

    def on_deactivate(self) -> ReturnType:
        """Stop running; the manager releases the claimed interfaces afterwards."""
        return ReturnType.OK

    def on_cleanup(self) -> ReturnType:
        """Undo ``on_configure``."""
        return ReturnType.OK

    @abstractmethod
    def update(self, time: float, period: float) -> ReturnType:
        """One control cycle: read ``self.state``, write ``self.command``."""
