"""Quality of service, with the two profiles the seed uses."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class Durability(StrEnum):
    """Whether a late subscriber receives messages published before it joined."""

    VOLATILE = "volatile"
    TRANSIENT_LOCAL = "transient_local"


@dataclass(frozen=True, slots=True)
class QoS:
    """Reliable delivery keeping the last ``depth`` messages per subscriber.

    With ``TRANSIENT_LOCAL`` durability the topic also keeps its last ``depth`` messages for
    subscribers that join later (ROS 2's latched topics).
    """

    depth: int = 10
    durability: Durability = Durability.VOLATILE

    def __post_init__(self) -> None:
        if self.depth < 1:
            raise ValueError(f"QoS depth must be at least 1, got {self.depth}")


def reliable(depth: int = 10) -> QoS:
    """Reliable, volatile, keep last ``depth``."""
    return QoS(depth=depth)


def latched(depth: int = 1) -> QoS:
    """Reliable, transient-local, keep last ``depth``: a late subscriber gets the last message."""
    return QoS(depth=depth, durability=Durability.TRANSIENT_LOCAL)
