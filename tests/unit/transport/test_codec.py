"""The wire codec: every message type round-trips; anything else is refused, never guessed."""

from __future__ import annotations

import numpy as np
import pytest

from bar.msgs import (
    ControlMode,
    Fault,
    FaultKind,
    Header,
    Imu,
    JointState,
    Joy,
    MITCommand,
    SafetyStatus,
    StandbyState,
)
from bar.transport.codec import CodecError, Reply, decode, encode, encode_reply

NAMES = ["left_knee", "right_knee", "waist_yaw"]


def messages() -> list[object]:
    a = np.array([0.1, -0.2, 0.3])
    return [
        JointState(Header(1.25, "base"), list(NAMES), a, 2 * a, 3 * a),
        Imu(Header(2.0), np.array([1.0, 0.0, 0.0, 0.0]), a, np.array([0.0, 0.0, 9.81])),
        Joy(Header(3.0), [0.5, -1.0], [0, 1, 0, 1]),
        MITCommand(Header(4.0, "remote_policy_controller"), list(NAMES), a, a, a, 10 * a, a),
        StandbyState(Header(5.0), True, 1, 0.75),
        SafetyStatus(Header(6.0), False, [Fault(FaultKind.TILT, "", 0.9, 0.6)], "tilt: 0.9"),
        ControlMode(Header(7.0), "remote", "remote_policy_controller", 1.5, "load", "büsy"),
        JointState(Header(8.0), [], np.zeros(0), np.zeros(0), np.zeros(0)),
        JointState(Header(9.0), [""], np.zeros(1), np.zeros(1), np.zeros(1)),
    ]


@pytest.mark.parametrize("message", messages(), ids=lambda m: type(m).__name__)
def test_round_trip(message: object) -> None:
    back = decode(encode(message))
    assert type(back) is type(message)
    for name in message.__slots__:  # type: ignore[attr-defined]
        ours, theirs = getattr(message, name), getattr(back, name)
        if isinstance(ours, np.ndarray):
            np.testing.assert_array_equal(ours, theirs)
            assert theirs.dtype == np.float64 and theirs.flags.writeable
        else:
            assert ours == theirs, name


def test_reply_round_trip() -> None:
    assert decode(encode_reply(False, "start_remote refused: standby not finished")) == Reply(
        False, "start_remote refused: standby not finished")


def test_non_finite_values_travel_so_the_receiver_can_reject_them() -> None:
    cmd = MITCommand(Header(), ["a"], np.array([np.nan]), np.zeros(1), np.zeros(1),
                     np.zeros(1), np.zeros(1))
    assert np.isnan(decode(encode(cmd)).position[0])


@pytest.mark.parametrize("cut", [5, 10, 20, -1])
def test_truncated_payload_is_refused(cut: int) -> None:
    data = encode(messages()[0])
    with pytest.raises(CodecError, match="truncated"):
        decode(data[:cut])


@pytest.mark.parametrize("data, match", [
    (b"", "bad magic"),
    (b"ROS\x01\x01", "bad magic"),
    (b"BAR\x02\x01", "version 2"),
    (b"BAR\x01\x63", "unknown message type 99"),
])
def test_garbage_is_refused(data: bytes, match: str) -> None:
    with pytest.raises(CodecError, match=match):
        decode(data)


def test_trailing_bytes_are_refused() -> None:
    with pytest.raises(CodecError, match="3 bytes trail"):
        decode(encode(messages()[4]) + b"xyz")


def test_unknown_type_cannot_be_encoded() -> None:
    with pytest.raises(CodecError, match="dict has no wire encoding"):
        encode({"a": 1})
