"""What a bridge lets in from Zenoh: only its topic's type, within the type's size limit.

Two real Zenoh sessions on loopback: the stack's bridge and a peer that puts raw payloads
on the stack's keys, as a hostile or broken process on the network would.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
import pytest
import zenoh

from bar.msgs import DiagnosticArray, DiagnosticStatus, Header, JointState, Joy, Level, MITCommand
from bar.transport import Bus
from bar.transport.codec import encode
from bar.transport.spec import TransportSpec
from bar.transport.zenoh_bridge import TransportError, ZenohBridge, bridge_counters, topic_key

WAIT_S = 30.0  # a bound on waiting, never an assertion about speed
PREFIX = "bar/r1"
JOY_KEY = topic_key(PREFIX, "/joy")


def free_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def wait_for(condition: Callable[[], bool], what: str) -> None:
    deadline = time.monotonic() + WAIT_S
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.01)


@dataclass
class Pair:
    bus: Bus
    stack: ZenohBridge
    peer: ZenohBridge

    def put(self, key: str, payload: bytes) -> None:
        # BLOCK: Zenoh's default for a put drops it when the link is busy; these must arrive.
        self.peer.session.put(key, payload, congestion_control=zenoh.CongestionControl.BLOCK)


@pytest.fixture
def pair() -> Iterator[Pair]:
    endpoint = free_endpoint()
    bus = Bus()
    stack = ZenohBridge(bus, listen=[endpoint], key_prefix=PREFIX, diagnostics=True,
                        subscribe=["/joy", "/remote_policy_controller/command"]).open()
    peer = ZenohBridge(Bus(), connect=[endpoint], key_prefix=PREFIX).open()
    # A subscriber's declaration needs a moment to reach the peer: wait until a put lands.
    wait_for(lambda: stack.session is not None and _delivered(peer, stack), "the link")
    try:
        yield Pair(bus, stack, peer)
    finally:
        peer.close()
        stack.close()


def _delivered(peer: ZenohBridge, stack: ZenohBridge) -> bool:
    peer.session.put(JOY_KEY, encode(pad([0] * 11)))
    time.sleep(0.02)
    return stack.received["/joy"] > 0


def pad(buttons: list[int]) -> Joy:
    return Joy(Header(1.0, "pad"), [0.0] * 8, buttons)


def joint_state() -> JointState:
    return JointState(Header(2.0), ["a"], np.ones(1), np.zeros(1), np.zeros(1))


def test_a_wrong_type_is_dropped_and_counted_never_delivered(pair: Pair) -> None:
    joys = pair.bus.subscribe("/joy")
    before = pair.stack.received["/joy"]
    pair.put(JOY_KEY, encode(joint_state()))
    pair.put(JOY_KEY, encode(pad([1] + [0] * 10)))
    wait_for(lambda: pair.stack.received["/joy"] > before, "the good Joy")
    wait_for(lambda: pair.stack.rejected["/joy"]["wrong_type"] == 1, "the rejection")
    got = joys.take()
    assert all(isinstance(m, Joy) for m in got) and got[-1].buttons[0] == 1
    assert pair.stack.counters()["rejected"] == {"/joy": {"wrong_type": 1}}


def test_a_payload_over_its_types_limit_is_dropped_before_decoding(pair: Pair) -> None:
    joys = pair.bus.subscribe("/joy")
    before = pair.stack.received["/joy"]
    huge = encode(pad([0] * 200_000))  # 800 kB; the Joy limit is 4 kB
    pair.put(JOY_KEY, huge)
    wait_for(lambda: pair.stack.rejected["/joy"]["too_large"] == 1, "the rejection")
    assert pair.stack.received["/joy"] == before and joys.take() == []
    # A command of a 23-joint robot is far below the MITCommand limit and goes through.
    names = [f"j{i}" for i in range(23)]
    z = np.zeros(23)
    command = MITCommand(Header(3.0), names, z, z, z, z, z)
    commands = pair.bus.subscribe("/remote_policy_controller/command")
    pair.put(topic_key(PREFIX, "/remote_policy_controller/command"), encode(command))
    wait_for(lambda: bool(commands._queue), "the command")
    assert commands.take()[0].joint_names == names


def test_limits_are_per_type_and_configurable() -> None:
    spec = TransportSpec(max_payload_bytes={"Joy": 64})
    assert spec.payload_limits()["Joy"] == 64
    assert spec.payload_limits()["MITCommand"] == 1 << 16
    bridge = ZenohBridge.for_stack(Bus(), spec)
    assert bridge.limits["Joy"] == 64
    with pytest.raises(ValueError, match="'Jyo' is not a message type"):
        TransportSpec(max_payload_bytes={"Jyo": 64})
    with pytest.raises(ValueError, match="greater than 0"):
        TransportSpec(max_payload_bytes={"Joy": 0})


def test_malformed_payloads_are_counted_by_reason(pair: Pair) -> None:
    good = encode(pad([0] * 11))
    pair.put(JOY_KEY, b"not a bar message")
    pair.put(JOY_KEY, good[:-3])  # truncated
    wait_for(lambda: pair.stack.rejected["/joy"]["malformed"] == 2, "two rejections")
    assert pair.stack.decode_errors["/joy"] == 2


def test_decoding_runs_in_zenohs_thread_and_the_bus_gets_a_finished_message(
    pair: Pair,
) -> None:
    threads: list[int] = []
    arrived = threading.Event()

    def on_joy(message: object) -> None:
        assert isinstance(message, Joy)  # decoded before it reaches any subscriber
        threads.append(threading.get_ident())
        arrived.set()

    pair.bus.subscribe("/joy", on_joy)
    queued = pair.bus.subscribe("/joy")
    pair.put(JOY_KEY, encode(pad([0, 1] + [0] * 9)))
    assert arrived.wait(WAIT_S)
    assert threading.get_ident() not in threads  # never the thread that polls the queue
    (msg,) = queued.take()[-1:]
    assert isinstance(msg, Joy) and msg.buttons[1] == 1


def test_rejections_appear_on_diagnostics_next_to_the_loops(pair: Pair) -> None:
    diagnostics = pair.bus.subscribe("/diagnostics")
    pair.put(JOY_KEY, encode(joint_state()))
    wait_for(lambda: pair.stack.rejected["/joy"]["wrong_type"] == 1, "the rejection")
    loop_status = DiagnosticStatus("loop", Level.OK, "500 Hz")
    pair.bus.publisher("/diagnostics").publish(DiagnosticArray(Header(4.0), [loop_status]))
    arrays = {a.status[0].name: a for a in diagnostics.take()}
    assert sorted(arrays) == ["loop", "transport"]  # the bridge adds one array per loop's
    assert arrays["loop"].status == [loop_status]
    theirs = arrays["transport"]
    assert theirs.header.stamp == 4.0
    (status,) = theirs.status
    assert status.name == "transport" and status.level is Level.WARN
    assert status.values["rejected//joy/wrong_type"] == 1.0
    assert status.values["received//joy"] >= 1.0
    assert "/joy wrong_type 1" in status.message


def test_bridge_counters_are_those_of_the_open_bridges_of_a_bus(pair: Pair) -> None:
    pair.put(JOY_KEY, b"junk")
    wait_for(lambda: pair.stack.rejected["/joy"]["malformed"] == 1, "the rejection")
    counters = bridge_counters(pair.bus)
    assert list(counters) == [PREFIX]
    assert counters[PREFIX]["rejected"] == {"/joy": {"malformed": 1}}
    assert bridge_counters(Bus()) == {}


def test_a_subscribed_topic_of_unknown_type_is_refused() -> None:
    with pytest.raises(TransportError, match="no message type known for /mystery"):
        ZenohBridge(Bus(), subscribe=["/mystery"])
    assert ZenohBridge(Bus(), subscribe=["/mystery"], types={"/mystery": "Imu"}).topic_types == {
        "/mystery": "Imu"}
    with pytest.raises(ValueError, match="no message type known for /mystery"):
        TransportSpec(subscribe=["/mystery"])
    assert TransportSpec(subscribe=["/mystery"], types={"/mystery": "Imu"}).types
