"""``bar/JointStateBroadcaster``: publishes measured joint states; claims no command interface.

The message is built only when someone subscribes, so an unobserved 500 Hz loop allocates
nothing here.
"""

from __future__ import annotations

from pydantic import Field

from bar.control import EFFORT, POSITION, VELOCITY, ControllerInterface, ControllerKind, ReturnType
from bar.control.interfaces import all_state_interfaces
from bar.controllers.params import ControllerParams
from bar.msgs import Header, JointState
from bar.topics import JOINT_STATES


class JointStateBroadcasterParams(ControllerParams):
    """Parameters of ``bar/JointStateBroadcaster``."""

    joints: list[str] = Field(
        default_factory=list, description="Joints to publish; empty → every joint of the robot."
    )
    topic: str = Field(default=JOINT_STATES.name, description="Where joint states go.")


class JointStateBroadcaster(ControllerInterface):
    """Publishes JointState on ``topic`` every update."""

    Params = JointStateBroadcasterParams
    kind = ControllerKind.BROADCASTER
    params: JointStateBroadcasterParams

    def joint_names(self) -> list[str]:
        """The published joints: the configured ones, or all of the robot's."""
        return list(self.params.joints) or list(self.context.robot_joints)

    def command_interface_configuration(self) -> list[str]:
        return []

    def state_interface_configuration(self) -> list[str]:
        return all_state_interfaces(self.joint_names())

    def on_configure(self) -> ReturnType:
        self._names = self.joint_names()
        self._pub = self.context.bus.publisher(self.params.topic, JOINT_STATES.qos)
        return ReturnType.OK

    def update(self, time: float, period: float) -> ReturnType:
        if self._pub.has_subscribers:
            s = self.state
            self._pub.publish(
                JointState(
                    Header(time),
                    self._names,
                    s[:, POSITION].copy(),
                    s[:, VELOCITY].copy(),
                    s[:, EFFORT].copy(),
                )
            )
        return ReturnType.OK
