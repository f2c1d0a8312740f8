"""What the five mode controllers share: each drives every joint it lists, completely.

A mode controller claims all five command interfaces of every joint in ``params.joints``.
That is what makes "one mode controller at a time" structural: two of them can never be
active together, because the controller manager refuses overlapping claims.
"""

from __future__ import annotations

from bar.control import ControllerInterface, all_command_interfaces


class ModeController(ControllerInterface):
    """Base of ZeroTorque, Damping, Standby, RLPolicy and RemotePolicy."""

    def command_interface_configuration(self) -> list[str]:
        """position, velocity, effort, stiffness and damping of every joint in ``joints``."""
        joints: list[str] = self.params.joints  # type: ignore[attr-defined]
        return all_command_interfaces(joints)
