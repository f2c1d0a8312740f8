
"""The robot file's ``transport:`` section: how the stack's topics reach other processes.

Zenoh carries them. By default the stack listens on loopback only (``tcp/127.0.0.1:7448``)
with multicast scouting and gossip off, so nothing leaves the machine and nothing on the
network is discovered; a policy runner or ``bar mode`` on the same machine connects to it.
To reach the stack from another machine, listen on an address the other machine can
reach (``tcp/0.0.0.0:7448`` or the robot's address) and give that endpoint to the other
side (``bar policy run CONFIG --connect tcp/ROBOT:7448``), or list a router in
``connect``. Port 7448 rather than Zenoh's 7447 so a local Zenoh router (``zenohd``,
rmw_zenoh's daemon) does not collide with it.

Every key carries the robot's name (``<key_prefix>/<namespace>/...``, the namespace
defaulting to ``robot.name``), so two stacks on one machine never read each other's
topics or answer each other's triggers. What comes in is checked per topic (its message
type, a size limit per type) and who may connect and put is set by ``auth`` and
``access`` (:mod:`bar.transport.security`). docs/transport.md has the whole story.
"""

from __future__ import annotations

import re
from typing import Annotated

from pydantic import Field, field_validator, model_validator

from bar.spec import StrictSpec
from bar.topics import STACK_PUBLISHES, STACK_SUBSCRIBES
from bar.transport.codec import MAX_PAYLOAD_BYTES, MESSAGE_TYPES
from bar.transport.security import AccessRule, AuthSpec
from bar.transport.topics import topic_types

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7448"
_ENDPOINT = re.compile(r"^[a-z0-9]+/\S+$")
_PORT = re.compile(r":(\d+)$")
"""The port of an endpoint ``proto/host:port`` (Zenoh options after ``#`` removed)."""
_TOPIC = re.compile(r"^/[A-Za-z0-9_]+(/[A-Za-z0-9_]+)*$")
_NAMESPACE_CHARS = re.compile(r"[^A-Za-z0-9_-]")


def namespace_of(robot_name: str) -> str:
    """A robot's name as one Zenoh key chunk (characters Zenoh reserves become ``_``)."""
    return _NAMESPACE_CHARS.sub("_", robot_name) or "_"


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
    namespace: str | None = Field(default=None, pattern=r"^[A-Za-z0-9_-]*$",
                                  description="Key chunk after key_prefix; default the "
                                              "robot's name; empty for none.")
    types: dict[str, str] = Field(default_factory=dict,
                                  description="Message type of subscribed topics bar does "
                                              "not know (topic: JointState, ...).")
    max_payload_bytes: dict[str, Annotated[int, Field(gt=0)]] = Field(default_factory=dict,
                                              description="Per message type: larger payloads "
                                                          "are dropped before decoding.")
    auth: AuthSpec | None = Field(default=None,
                                  description="User/password and/or mutual TLS.")
    access: list[AccessRule] = Field(default_factory=list,
                                     description="Who may put which topics and call which "
                                                 "services; empty: anyone who connects.")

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

    @model_validator(mode="after")
    def _inbound_checks(self) -> TransportSpec:
        topic_types(self.subscribe, self.types)  # ValueError naming a topic of unknown type
        for name in self.max_payload_bytes:
            if name not in MESSAGE_TYPES:
                raise ValueError(f"max_payload_bytes: {name!r} is not a message type; known: "
                                 f"{', '.join(MESSAGE_TYPES)}")
        tls = [e for e in self.listen + self.connect if e.startswith("tls/")]
        has_tls = self.auth is not None and self.auth.tls is not None
        if has_tls and len(tls) != len(self.listen + self.connect):
            raise ValueError("auth.tls is set: every listen and connect endpoint must be tls/...")
        if tls and not has_tls:
            raise ValueError(f"{tls[0]} is a TLS endpoint: auth.tls names the certificates")
        for rule in self.access:
            if rule.user is not None and (self.auth is None or self.auth.users_file is None):
                raise ValueError(f"access names user {rule.user!r}: auth.users_file must "
                                 "list who may connect")
            if rule.cert_common_name is not None and not has_tls:
                raise ValueError(f"access names cert_common_name {rule.cert_common_name!r}: "
                                 "that needs auth.tls")
            for topic in rule.put:
                if topic not in self.subscribe:
                    raise ValueError(f"access lets {rule.user or rule.cert_common_name} put "
                                     f"{topic}, which the stack does not subscribe to")
        return self

    def payload_limits(self) -> dict[str, int]:
        """Largest accepted payload per message type: the defaults, then this file's."""
        return MAX_PAYLOAD_BYTES | self.max_payload_bytes

    def key_space(self) -> str:
        """The prefix of every key: ``<key_prefix>/<namespace>`` (or ``key_prefix`` alone)."""
        return f"{self.key_prefix}/{self.namespace}" if self.namespace else self.key_prefix

    def peer_endpoints(self) -> list[str]:
        """Where another process on this machine reaches the stack (its listen endpoints)."""
        return [e.replace("0.0.0.0", "127.0.0.1").replace("[::]", "[::1]")
                for e in self.listen] or list(self.connect)
