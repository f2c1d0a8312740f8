"""Which topics the Zenoh bridge may take *in* from the network: never the stack's own.

A bridged subscription (``transport.subscribe``) publishes whatever a peer puts on the key
onto the stack's bus. For a topic that something inside the stack publishes, that makes a
peer a second publisher of it: ``/standby_controller/state`` from outside forges "standby
finished" and unlocks the policy states, ``/safety_status`` from outside says "OK" to every
reader of it. So a subscribed topic may be none of:

* the topics the stack publishes (:data:`~bar.topics.STACK_PUBLISHES`: joint
  states, IMU, control mode, safety status, standby state), whether or not they are bridged
  out;
* the mode manager's ``standby_state_topic`` and each standby controller's ``~/state``
  (they gate the ``standby_finished`` guard);
* the safety monitor's ``/safety_status`` (the ``safety_ok`` guard);
* a broadcaster's ``topic`` (measured joint states).
"""

from __future__ import annotations

from collections.abc import Mapping

from bar.config.robot import RobotConfig
from bar.control import ControllerKind
from bar.controllers.params import ControllerParams
from bar.topics import CONTROLLER_STATE, SAFETY_STATUS, STACK_PUBLISHES


def internal_topics(
    config: RobotConfig,
    kinds: Mapping[str, ControllerKind],
    params: Mapping[str, ControllerParams],
) -> dict[str, str]:
    """Topic → who publishes it inside the stack (and which guard it gates, if any)."""
    out = {topic: "the stack" for topic in STACK_PUBLISHES}
    out[SAFETY_STATUS.name] = "the safety monitor, and it gates the safety_ok guard"
    out[config.mode_manager.standby_state_topic] = (
        "the standby controller, and it gates the standby_finished guard")
    for name, kind in kinds.items():
        if kind is ControllerKind.STANDBY:
            out[CONTROLLER_STATE.of(name).name] = (
                f"standby controller {name}, and it gates the standby_finished guard")
        elif kind is ControllerKind.BROADCASTER:
            topic = getattr(params.get(name), "topic", None)
            if isinstance(topic, str):
                out[topic] = f"broadcaster {name} (measured joint states)"
    return out


def bridged_topic_problems(
    config: RobotConfig,
    kinds: Mapping[str, ControllerKind],
    params: Mapping[str, ControllerParams],
) -> list[tuple[int, str]]:
    """(index in ``transport.subscribe``, message) for each subscription on an internal topic."""
    internal = internal_topics(config, kinds, params)
    out: list[tuple[int, str]] = []
    for i, topic in enumerate(config.transport.subscribe):
        who = internal.get(topic)
        if who is not None:
            out.append((i, (
                f"{topic} is published inside the stack by {who}; subscribing to it from "
                "Zenoh would let any peer publish it too (forge it). Bridge it out in "
                "transport.publish instead")))
    return out
