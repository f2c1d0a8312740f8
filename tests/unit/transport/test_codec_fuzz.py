"""Random and mutated bytes through the codec: only CodecError, never an unbounded allocation."""

from __future__ import annotations

import contextlib
import struct
import tracemalloc

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bar.msgs import ControlMode, Fault, FaultKind, Header, Joy, SafetyStatus
from bar.transport.codec import (
    MAGIC,
    MAX_PAYLOAD_BYTES,
    MESSAGE_TYPES,
    VERSION,
    CodecError,
    decode,
    encode,
    message_type,
)

FUZZ = settings(max_examples=300, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])
VALID = [
    encode(Joy(Header(3.0, "pad"), [0.5, -1.0], [0, 1, 0, 1])),
    encode(SafetyStatus(Header(6.0), False, [Fault(FaultKind.TILT, "j", 0.9, 0.6)], "tilt")),
    encode(ControlMode(Header(7.0), "remote", "remote_policy_controller", 1.5, "load", "x")),
]
TYPE_IDS = [1, 2, 3, 4, 5, 6, 7, 100]


def _decode_or_codec_error(data: bytes) -> None:
    with contextlib.suppress(CodecError):  # the one error decode may raise
        decode(data)


@FUZZ
@given(st.binary(max_size=512))
def test_random_bytes_raise_only_codec_error(data: bytes) -> None:
    _decode_or_codec_error(data)


@FUZZ
@given(st.sampled_from(TYPE_IDS), st.binary(max_size=256))
def test_a_valid_header_then_random_bytes_raise_only_codec_error(type_id: int,
                                                                 body: bytes) -> None:
    _decode_or_codec_error(MAGIC + bytes((VERSION, type_id)) + body)


@FUZZ
@given(st.sampled_from(VALID), st.data())
def test_mutated_messages_raise_only_codec_error(valid: bytes, data: st.DataObject) -> None:
    buf = bytearray(valid)
    for _ in range(data.draw(st.integers(1, 6))):
        at = data.draw(st.integers(5, len(buf) - 1))
        buf[at] = data.draw(st.integers(0, 255))
    cut = data.draw(st.integers(5, len(buf)))
    _decode_or_codec_error(bytes(buf[:cut]))


def _joy_claiming(count: int, field: str) -> bytes:
    head = MAGIC + bytes((VERSION, 3)) + struct.pack("<d", 0.0) + struct.pack("<I", 0)
    if field == "axes":
        return head + struct.pack("<I", count) + b"\x00" * 16
    return head + struct.pack("<I", 0) + struct.pack("<I", count) + b"\x00" * 16


@pytest.mark.parametrize("field", ["axes", "buttons"])
def test_a_count_of_two_to_the_31_is_refused_before_allocating(field: str) -> None:
    data = _joy_claiming(2**31, field)
    tracemalloc.start()
    try:
        with pytest.raises(CodecError, match="truncated"):
            decode(data)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 1 << 20, f"decoding a 42-byte payload allocated {peak} bytes"


def test_message_type_reads_the_header_only() -> None:
    assert message_type(VALID[0]) == "Joy"
    assert message_type(MAGIC + bytes((VERSION, 3))) == "Joy"  # no body needed
    with pytest.raises(CodecError, match="unknown message type 99"):
        message_type(MAGIC + bytes((VERSION, 99)))
    with pytest.raises(CodecError, match="bad magic"):
        message_type(b"\x00" * 8)


def test_every_encodable_type_has_a_size_limit() -> None:
    assert set(MAX_PAYLOAD_BYTES) == set(MESSAGE_TYPES)
    pad = Joy(Header(0.0), list(np.zeros(8)), [0] * 11)
    assert len(encode(pad)) < MAX_PAYLOAD_BYTES["Joy"]
