
"""The robot file's ``transport:`` section: how the stack's topics reach other processes.

Zenoh carries them. By default the stack listens on loopback only (``tcp/127.0.0.1:7448``)
with multicast scouting and gossip off, so nothing leaves the machine and nothing on the
network is discovered; a policy runner or ``bar mode`` on the same machine connects to it.
To reach the stack from another machine, listen on an address the other machine can
reach (``tcp/0.0.0.0:7448`` or the robot's address) and give that endpoint to the other
side (``bar policy run CONFIG --connect tcp/ROBOT:7448``), or list a router in
``connect``. Port 7448 rather than Zenoh's 7447 so a local Zenoh router (``zenohd``,
rmw_zenoh's daemon) does not collide with it.
"""

from __future__ import annotations

import re

from pydantic import Field, field_validator, model_validator

from bar.spec import StrictSpec

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7448"
STACK_PUBLISHES = (
    "/lite/joint_states",
    "/imu/data",
    "/control_mode",
    "/safety_status",
    "/standby_controller/state",
)
"""Topics the stack sends to Zenoh by default."""
STACK_SUBSCRIBES = ("/remote_policy_controller/command", "/joy")
"""Topics the stack takes from Zenoh by default."""
_ENDPOINT = re.compile(r"^[a-z0-9]+/\S+$")
_PORT = re.compile(r":(\d+)$")
"""The port of an endpoint ``proto/host:port`` (Zenoh options after ``#`` removed)."""
_TOPIC = re.compile(r"^/[A-Za-z0-9_]+(/[A-Za-z0-9_]+)*$")


class TransportSpec(StrictSpec):
    """``transport:`` — the Zenoh bridge of the stack."""


    listen: list[str] = Field(default_factory=lambda: [DEFAULT_ENDPOINT],
                              description="Zenoh endpoints the stack listens on.")
    connect: list[str] = Field(default_factory=list,
                               description="Zenoh endpoints (routers, peers) it connects to.")
    key_prefix: str = Field(default="bar", pattern=r"^[A-Za-z0-9_]+$",
                            description="Zenoh key of topic /a/b is <key_prefix>/a/b.")
    publish: list[str] = Field(default_factory=lambda: list(STACK_PUBLISHES),
                               description="Bus topics sent to Zenoh.")
    subscribe: list[str] = Field(default_factory=lambda: list(STACK_SUBSCRIBES),
                                 description="Zenoh topics published on the bus.")
    services: bool = Field(default=True,
                           description="Offer the trigger services (/bar/mode/*) as queryables.")

    @field_validator("listen", "connect")
    @classmethod
    def _endpoints(cls, endpoints: list[str]) -> list[str]:
        for e in endpoints:
            if not _ENDPOINT.match(e):
                raise ValueError(f"{e!r} is not a Zenoh endpoint like {DEFAULT_ENDPOINT}")
            port = _PORT.search(e.split("#", 1)[0])
            if port and not 1 <= int(port[1]) <= 65535:
                raise ValueError(f"{e!r}: port {port[1]} is not a TCP/UDP port (1 to 65535)")
        return endpoints

    @field_validator("publish", "subscribe")
    @classmethod
    def _topics(cls, topics: list[str]) -> list[str]:
        for t in topics:
            if not _TOPIC.match(t):
                raise ValueError(f"{t!r} is not a topic name like /lite/joint_states")
        return topics

    @model_validator(mode="after")
    def _disjoint(self) -> TransportSpec:
        both = sorted(set(self.publish) & set(self.subscribe))
        if both:
            raise ValueError(f"{both} are both published and subscribed: a topic crosses the "
                             "bridge in one direction only")
        return self

    def peer_endpoints(self) -> list[str]:
        """Where another process on this machine reaches the stack (its listen endpoints)."""
        return [e.replace("0.0.0.0", "127.0.0.1").replace("[::]", "[::1]")
                for e in self.listen] or list(self.connect)
