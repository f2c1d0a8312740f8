"""SocketPairBus: python-can frames between two processes' ends of a socket pair."""

from __future__ import annotations

import select

import can
import pytest

from bar.hardware.mit.socket_bus import FRAME_SIZE, SocketPairBus, bus_pair


@pytest.fixture
def ends():  # type: ignore[no-untyped-def]
    a, b = bus_pair("can0")
    driver, firmware = SocketPairBus("can0", a), SocketPairBus("can0", b)
    yield driver, firmware
    driver.shutdown()
    firmware.shutdown()


@pytest.mark.parametrize("msg", [
    can.Message(arbitration_id=0x11, data=bytes(range(8)), is_extended_id=False),
    can.Message(arbitration_id=0x00, data=b"\x01\x7f\xff\x7f\xf7\xff", is_extended_id=False),
    can.Message(arbitration_id=0x1234567, data=b"\xaa", is_extended_id=True),
    can.Message(arbitration_id=0x22, is_remote_frame=True, dlc=0, is_extended_id=False),
    can.Message(arbitration_id=0x3, is_error_frame=True, data=bytes(8), is_extended_id=False),
])
def test_a_frame_arrives_as_sent(ends, msg: can.Message) -> None:  # type: ignore[no-untyped-def]
    driver, firmware = ends
    driver.send(msg)
    got = firmware.recv(timeout=1.0)
    assert got is not None
    assert got.arbitration_id == msg.arbitration_id
    assert bytes(got.data) == bytes(msg.data)
    assert (got.is_extended_id, got.is_remote_frame, got.is_error_frame) == (
        msg.is_extended_id, msg.is_remote_frame, msg.is_error_frame)
    assert got.channel == "can0"


def test_nothing_to_read_is_none_and_the_descriptor_says_when_there_is(ends) -> None:  # type: ignore[no-untyped-def]
    driver, firmware = ends
    assert firmware.recv(timeout=0.0) is None
    assert firmware.recv(timeout=0.01) is None
    assert select.select([firmware.fileno()], [], [], 0.0)[0] == []
    driver.send(can.Message(arbitration_id=1, data=b"\x01", is_extended_id=False))
    assert select.select([firmware.fileno()], [], [], 5.0)[0] == [firmware.fileno()]
    assert firmware.recv(timeout=0.0) is not None


def test_each_datagram_is_one_socketcan_frame(ends) -> None:  # type: ignore[no-untyped-def]
    driver, firmware = ends
    for i in range(5):
        driver.send(can.Message(arbitration_id=i, data=bytes([i]), is_extended_id=False))
    raw = firmware._sock.recv(100)
    assert len(raw) == FRAME_SIZE == 16
    assert [firmware.recv(timeout=1.0).arbitration_id for _ in range(4)] == [1, 2, 3, 4]  # type: ignore[union-attr]


def test_a_peer_that_is_gone_is_a_can_error_both_ways() -> None:
    a, b = bus_pair("can1")
    driver, firmware = SocketPairBus("can1", a), SocketPairBus("can1", b)
    firmware.shutdown()
    with pytest.raises(can.CanOperationError, match="other end"):
        driver.recv(timeout=1.0)
    with pytest.raises(can.CanOperationError, match="other end"):
        driver.send(can.Message(arbitration_id=1, data=b"", is_extended_id=False))
    driver.shutdown()
