"""Two bridges in one process over Zenoh on loopback: topics, services, liveliness, bad input."""

from __future__ import annotations

import socket
import threading
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pytest

from bar.msgs import ControlMode, Header, JointState, MITCommand
from bar.runtime.lockstep import ChangeGate, content_of
from bar.transport import Bus
from bar.transport.codec import Reply
from bar.transport.zenoh_bridge import TransportError, ZenohBridge, topic_key

WAIT_S = 30.0  # generous: a bound on waiting, never an assertion about speed


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


@dataclass
class Answer:
    success: bool
    message: str


class Inbox:
    """Collects messages from any thread."""

    def __init__(self) -> None:
        self.items: list[object] = []
        self.event = threading.Event()

    def __call__(self, message: object) -> None:
        self.items.append(message)
        self.event.set()

    def wait(self, count: int = 1) -> list[object]:
        while len(self.items) < count:
            assert self.event.wait(WAIT_S), f"got {len(self.items)} of {count}"
            self.event.clear()
        return self.items


@pytest.fixture
def pair() -> Iterator[tuple[Bus, ZenohBridge, Bus, ZenohBridge]]:
    endpoint = free_endpoint()
    stack_bus, peer_bus = Bus(), Bus()
    stack_bus.advertise("/bar/mode/damp", lambda _: Answer(True, "damp: standby → damping"))
    stack = ZenohBridge(stack_bus, listen=[endpoint], publish=["/lite/joint_states"],
                        subscribe=["/remote_policy_controller/command"],
                        services=stack_bus.services()).open()
    peer = ZenohBridge(peer_bus, connect=[endpoint], subscribe=["/lite/joint_states"],
                       publish=["/remote_policy_controller/command"]).open()
    peer.watch_alive("stack")
    stack.declare_alive("stack")
    assert peer.wait_alive("stack", WAIT_S)
    try:
        yield stack_bus, stack, peer_bus, peer
    finally:
        peer.close()
        stack.close()


def state(stamp: float) -> JointState:
    return JointState(Header(stamp), ["a", "b"], np.array([1.0, 2.0]), np.zeros(2), np.zeros(2))


def test_topics_cross_in_their_direction(pair: tuple[Bus, ZenohBridge, Bus, ZenohBridge]) -> None:
    stack_bus, stack, peer_bus, _peer = pair
    states, commands = Inbox(), Inbox()
    peer_bus.subscribe("/lite/joint_states", states)
    stack_bus.subscribe("/remote_policy_controller/command", commands)
    pub = stack_bus.publisher("/lite/joint_states")
    for k in range(3):
        pub.publish(state(0.002 * k))
    got = states.wait(3)
    assert [m.header.stamp for m in got] == [0.0, 0.002, 0.004]  # type: ignore[attr-defined]
    cmd = MITCommand(Header(0.004), ["a", "b"], np.ones(2), np.zeros(2), np.zeros(2),
                     np.full(2, 50.0), np.ones(2))
    peer_bus.publisher("/remote_policy_controller/command").publish(cmd)
    back = commands.wait()[0]
    assert isinstance(back, MITCommand)
    np.testing.assert_array_equal(back.stiffness, [50.0, 50.0])
    assert stack.sent["/lite/joint_states"] == 3
    assert stack.received["/remote_policy_controller/command"] == 1


def test_an_undecodable_payload_is_counted_and_dropped(
    pair: tuple[Bus, ZenohBridge, Bus, ZenohBridge],
) -> None:
    stack_bus, stack, peer_bus, peer = pair
    commands = Inbox()
    stack_bus.subscribe("/remote_policy_controller/command", commands)
    key = topic_key("bar", "/remote_policy_controller/command")
    peer.session.put(key, b"not a bar message")
    good = MITCommand(Header(1.0), ["a"], np.ones(1), np.zeros(1), np.zeros(1), np.ones(1),
                      np.ones(1))
    peer_bus.publisher("/remote_policy_controller/command").publish(good)
    assert commands.wait()[0].header.stamp == 1.0  # type: ignore[attr-defined]
    assert stack.decode_errors["/remote_policy_controller/command"] == 1
    assert len(commands.items) == 1


def test_services_are_queryables(pair: tuple[Bus, ZenohBridge, Bus, ZenohBridge]) -> None:
    _, _, _, peer = pair
    assert peer.call("/bar/mode/damp", WAIT_S) == Reply(True, "damp: standby → damping")
    assert peer.call("/bar/mode/nothing", 0.5) is None


def test_liveliness_drops_when_the_peer_closes(
    pair: tuple[Bus, ZenohBridge, Bus, ZenohBridge],
) -> None:
    _, stack, _, peer = pair
    assert peer.is_alive("stack")
    stack.close()
    assert peer.wait_alive("stack", WAIT_S, alive=False)


def test_a_busy_endpoint_is_a_clear_error() -> None:
    endpoint = free_endpoint()
    with ZenohBridge(Bus(), listen=[endpoint]), pytest.raises(
        TransportError, match=f"{endpoint} is already in use .another bar stack or a Zenoh "
                              "router listens there.: give this robot's transport.listen "
                              "another port"
    ):
        ZenohBridge(Bus(), listen=[endpoint]).open()


def test_an_endpoint_that_cannot_be_opened_names_itself() -> None:
    with pytest.raises(TransportError, match=r"Zenoh could not open on tcp/256\.1\.1\.1:1"):
        ZenohBridge(Bus(), listen=["tcp/256.1.1.1:1"]).open()


def test_a_topic_cannot_cross_both_ways() -> None:
    with pytest.raises(ValueError, match="both published and subscribed"):
        ZenohBridge(Bus(), publish=["/x"], subscribe=["/x"])


def test_resend_puts_the_last_payload_again_to_zenoh_only(
    pair: tuple[Bus, ZenohBridge, Bus, ZenohBridge],
) -> None:
    stack_bus, stack, peer_bus, _peer = pair
    remote, local = Inbox(), Inbox()
    peer_bus.subscribe("/lite/joint_states", remote)
    stack_bus.subscribe("/lite/joint_states", local)
    assert stack.resend(["/lite/joint_states"]) == 0  # nothing sent yet: nothing to resend
    stack_bus.publisher("/lite/joint_states").publish(state(0.02))
    assert stack.resend(["/lite/joint_states", "/not/published"]) == 1
    got = remote.wait(2)
    assert [m.header.stamp for m in got] == [0.02, 0.02]  # type: ignore[attr-defined]
    assert len(local.items) == 1  # the bus's own subscribers see it once
    assert stack.sent["/lite/joint_states"] == 1
    assert stack.counters()["resent"] == {"/lite/joint_states": 1}


def test_a_change_gate_sends_changes_and_holds_back_repeats_on_zenoh_only() -> None:
    endpoint = free_endpoint()
    stack_bus, peer_bus = Bus(), Bus()
    stack = ZenohBridge(stack_bus, listen=[endpoint], publish=["/control_mode"]).open()
    peer = ZenohBridge(peer_bus, connect=[endpoint], subscribe=["/control_mode"]).open()
    try:
        stack.declare_alive("stack")
        peer.watch_alive("stack")
        assert peer.wait_alive("stack", WAIT_S)
        remote, local = Inbox(), Inbox()
        peer_bus.subscribe("/control_mode", remote)
        stack_bus.subscribe("/control_mode", local)
        gate = ChangeGate(0.02, content_of(ControlMode), lambda: False, heartbeat_s=10.0)
        stack.gate("/control_mode", gate)
        pub = stack_bus.publisher("/control_mode")
        for k in range(10):  # standby at 50 Hz, then the switch, then remote at 50 Hz
            pub.publish(ControlMode(Header(0.02 * k), "standby", "", 0.02 * k))
        pub.publish(ControlMode(Header(0.19), "remote", "remote_policy_controller", 0.0))
        for k in range(10, 20):
            pub.publish(ControlMode(Header(0.02 * k), "remote", "remote_policy_controller"))
        pub.publish(ControlMode(Header(0.4), "damping", "damping_controller", 0.0))
        got = remote.wait(3)  # in order: the last change came after every earlier one
        assert [(m.header.stamp, m.state) for m in got] == [  # type: ignore[attr-defined]
            (0.0, "standby"), (0.19, "remote"), (0.4, "damping")]
        assert len(local.items) == 22  # the bus's own subscribers see every one
        assert stack.sent["/control_mode"] == 3 and (gate.passed, gate.held_back) == (3, 19)
        assert stack.resend(["/control_mode"]) == 1  # the last one sent, again
        assert [m.state for m in remote.wait(4)][-1] == "damping"  # type: ignore[attr-defined]
    finally:
        peer.close()
        stack.close()
