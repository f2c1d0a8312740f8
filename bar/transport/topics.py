"""Which message type each bridged topic carries.

A bridge delivers a sample from Zenoh only if it is of its topic's type (anything else is
dropped and counted, see :mod:`bar.transport.zenoh_bridge`). The topics bar itself uses
are declared in :mod:`bar.topics`; a robot file names the type of any other subscribed topic in
``transport.types``.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from bar.topics import TOPICS
from bar.transport.codec import MESSAGE_TYPES

KNOWN_TOPIC_TYPES: dict[str, str] = {
    t.name: t.type for t in TOPICS if t.type in MESSAGE_TYPES
}
"""Topic → message type name, for the topics bar's own nodes publish and read."""


def topic_types(topics: Iterable[str] | Mapping[str, str | type],
                extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """Each topic's message type name; ValueError naming any topic whose type is unknown.

    ``topics`` is a list of names (types from ``extra``, then :data:`KNOWN_TOPIC_TYPES`)
    or a mapping topic → type (a class or its name).
    """
    out: dict[str, str] = {}
    unknown: list[str] = []
    given = topics if isinstance(topics, Mapping) else dict.fromkeys(topics)
    for topic, kind in given.items():
        name = kind.__name__ if isinstance(kind, type) else kind
        if name is None:
            name = (extra or {}).get(topic) or KNOWN_TOPIC_TYPES.get(topic)
        if name is None:
            unknown.append(topic)
            continue
        if name not in MESSAGE_TYPES:
            raise ValueError(f"{topic}: {name!r} is not a message type; known: "
                             f"{', '.join(MESSAGE_TYPES)}")
        out[topic] = name
    if unknown:
        raise ValueError(f"no message type known for {', '.join(unknown)}: name it in "
                         "transport.types (topic: type, e.g. /my/state: JointState)")
    return out
