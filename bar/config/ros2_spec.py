"""The robot file's ``ros2:`` section: whether and how the stack joins a ROS 2 graph.

Used by :mod:`bar.ros2.bridge`; here, in config, because the robot file's schema holds it.
"""

from __future__ import annotations

from pydantic import Field

from bar.spec import StrictSpec

DEFAULT_NODE = "bar"


class Ros2Spec(StrictSpec):
    """``ros2:`` — the ROS 2 bridge of the stack (``bar sim --ros2`` / ``bar run --ros2``)."""

    enabled: bool = Field(default=False,
                          description="Join the ROS 2 graph without --ros2 on the command line.")
    node_name: str = Field(default=DEFAULT_NODE, pattern=r"^[A-Za-z][A-Za-z0-9_]*$",
                           description="The bridge's ROS 2 node name.")
    namespace: str = Field(default="", pattern=r"^(/[A-Za-z][A-Za-z0-9_]*)*$",
                           description="ROS 2 namespace of the node ('' = the root).")
    domain_id: int | None = Field(default=None, ge=0, le=232,
                                  description="ROS_DOMAIN_ID; default: the environment's, else 0.")
    localhost_only: bool = Field(
        default=True,
        description="Discover and talk only on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE="
                    "LOCALHOST); false: the environment's setting (SUBNET by default).")
    publish_rate_hz: float = Field(
        default=100.0, gt=0, le=1000,
        description="Highest rate /lite/joint_states and /imu/data are sent at (wall clock).")
