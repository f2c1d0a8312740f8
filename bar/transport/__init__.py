"""Topics: the in-process bus with ROS 2-like QoS, and the realtime hand-off buffer."""

from bar.qos import Durability, QoS, latched, reliable
from bar.transport.bus import Bus, Publisher, Subscription
from bar.transport.realtime_buffer import RealtimeBuffer

__all__ = [
    "Bus",
    "Durability",
    "Publisher",
    "QoS",
    "RealtimeBuffer",
    "Subscription",
    "latched",
    "reliable",
]
