"""The MIT codec against the firmware's arithmetic: ranges, round trips, special frames."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bar.hardware.mit.codec import (
    FORMAT_CODES,
    Ranges,
    ReplyFormat,
    Special,
    command_counts,
    decode_commands,
    decode_replies,
    encode_commands,
    encode_replies,
    special_frame,
    special_kind,
    unpack_command_counts,
)
from bar.hardware.mit.motors import PRESETS

F32 = np.float32
AK80_9 = Ranges.symmetric(12.5, 50.0, 500.0, 5.0, 18.0)
FIELDS = ("p", "v", "kp", "kd", "t")
BITS = {"p": 16, "v": 12, "kp": 12, "kd": 12, "t": 12}


def firmware_float_to_uint(x: float, lo: float, hi: float, bits: int) -> int:
    """The reference C, one float32 operation at a time (fminf(fmaxf(...)) then the cast)."""
    x32, lo32, hi32 = F32(x), F32(lo), F32(hi)
    x32 = F32(min(max(x32, lo32), hi32)) if x32 == x32 else lo32  # fmaxf(lo, NaN) = lo
    span = F32(hi32 - lo32)
    scaled = F32(F32(x32 - lo32) * F32((1 << bits) - 1))
    return int(F32(scaled / span))


def one(p: float = 0.0, v: float = 0.0, kp: float = 0.0, kd: float = 0.0, t: float = 0.0,
        r: Ranges = AK80_9) -> bytes:
    frames, _ = encode_commands(np.array([p]), np.array([v]), np.array([kp]), np.array([kd]),
                                np.array([t]), r)
    return frames[0].tobytes()


def test_zero_command_is_the_well_known_frame() -> None:
    assert one().hex().upper() == "7FFF7FF0000007FF"


def test_fields_at_their_ends_are_zero_and_all_ones() -> None:
    assert one(-12.5, -50.0, 0.0, 0.0, -18.0).hex() == "0000000000000000"
    top = one(12.5, 50.0, 500.0, 5.0, 18.0)
    assert top.hex() == "ffffffffffffffff"  # all ones is not a special frame
    c = unpack_command_counts(np.frombuffer(top, dtype=np.uint8).reshape(1, 8))
    assert (int(c.p[0]), int(c.v[0]), int(c.kp[0]), int(c.kd[0]), int(c.t[0])) == (
        0xFFFF, 0xFFF, 0xFFF, 0xFFF, 0xFFF)


def test_beyond_the_range_clamps_and_nan_is_the_minimum() -> None:
    assert one(99.0, 1e9, 1e6, 77.0, 1e3) == one(12.5, 50.0, 500.0, 5.0, 18.0)
    assert one(-99.0, -1e9, -5.0, -1.0, -1e3) == one(-12.5, -50.0, 0.0, 0.0, -18.0)
    assert one(float("nan"), float("nan"), float("nan"), float("nan"), float("nan")) == bytes(8)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_counts_match_the_reference_arithmetic_for_every_preset(name: str) -> None:
    m = PRESETS[name]
    r = Ranges.symmetric(m.position_max, m.velocity_max, m.kp_max, m.kd_max, m.torque_max)
    rng = np.random.default_rng(7)
    ends = {"p": m.position_max, "v": m.velocity_max, "kp": m.kp_max, "kd": m.kd_max,
            "t": m.torque_max}
    values = {}
    for f, hi in ends.items():
        lo = 0.0 if f in ("kp", "kd") else -hi
        inside = rng.uniform(lo, hi, 200)
        special = np.array([lo, hi, lo - 1.0, hi + 1.0, (lo + hi) / 2, np.nextafter(hi, 0)])
        values[f] = np.concatenate((inside, special, rng.uniform(lo - hi, 2 * hi, 50)))
    c = command_counts(values["p"], values["v"], values["kp"], values["kd"], values["t"],
                       Ranges.symmetric(r.p_max, r.v_max, r.kp_max, r.kd_max, r.t_max,
                                        n=len(values["p"])))
    for f in FIELDS:
        hi = ends[f]
        lo = 0.0 if f in ("kp", "kd") else -hi
        expected = [firmware_float_to_uint(float(x), lo, hi, BITS[f]) for x in values[f]]
        assert getattr(c, f).tolist() == expected, f


@given(st.lists(st.tuples(*[st.floats(-1e4, 1e4)] * 5), min_size=1, max_size=30))
def test_round_trip_is_within_one_count_of_the_clamped_value(rows: list[tuple[float, ...]]) -> None:
    a = np.array(rows, dtype=np.float64)
    r = Ranges.symmetric(12.5, 50.0, 500.0, 5.0, 18.0, n=len(a))
    frames, _ = encode_commands(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], r)
    back = decode_commands(frames, r)
    for col, f in enumerate(FIELDS):
        lo, hi = getattr(r, f"{f}_min"), getattr(r, f"{f}_max")
        clamped = np.clip(a[:, col], lo.astype(np.float64), hi.astype(np.float64))
        count = r.count(f)
        assert np.all(np.abs(getattr(back, f) - clamped) <= count * (1 + 1e-5) + 1e-6), f


@pytest.mark.parametrize("kind", list(Special))
def test_a_command_that_would_be_a_special_frame_moves_one_position_count(kind: Special) -> None:
    r = AK80_9
    t_count = int(kind) | 0xF00  # the torque field's low byte is the frame's last byte
    t = float(np.float64(t_count) * 36.0 / 4095.0 - 18.0) + 1e-4
    assert firmware_float_to_uint(t, -18.0, 18.0, 12) == t_count
    naive = command_counts(np.array([12.5]), np.array([50.0]), np.array([500.0]),
                           np.array([5.0]), np.array([t]), r)
    assert (int(naive.p[0]), int(naive.t[0])) == (0xFFFF, t_count)
    frames, moved = encode_commands(np.array([12.5, 0.0]), np.array([50.0, 0.0]),
                                    np.array([500.0, 0.0]), np.array([5.0, 0.0]),
                                    np.array([t, 0.0]), Ranges.symmetric(12.5, 50, 500, 5, 18, n=2))
    assert moved == 1
    assert special_kind(frames[0].tobytes()) is None
    assert frames[0].tobytes() == b"\xff\xfe" + b"\xff" * 5 + bytes([int(kind)])
    assert frames[1].tobytes().hex().upper() == "7FFF7FF0000007FF"


def test_commands_near_but_not_at_a_special_frame_are_untouched() -> None:
    for t_count in (0xFFA, 0xFFF):
        t = float(t_count * 36.0 / 4095.0 - 18.0) + 1e-4
        frames, moved = encode_commands(np.array([12.5]), np.array([50.0]), np.array([500.0]),
                                        np.array([5.0]), np.array([t]), AK80_9)
        assert moved == 0
        assert frames[0, 0] == 0xFF and frames[0, 1] == 0xFF


def test_special_frames() -> None:
    assert special_frame(Special.ENTER_MOTOR_MODE).hex() == "fffffffffffffffc"
    assert special_frame(Special.EXIT_MOTOR_MODE).hex() == "fffffffffffffffd"
    assert special_frame(Special.SET_ZERO).hex() == "fffffffffffffffe"
    assert special_frame(Special.CLEAR_ERROR).hex() == "fffffffffffffffb"
    for kind in Special:
        assert special_kind(special_frame(kind)) is kind
    assert special_kind(b"\xff" * 8) is None
    assert special_kind(b"\xff" * 6 + b"\xfe\xfc") is None
    assert special_kind(b"\xff" * 7) is None


def _decode(frame: bytes, fmt: ReplyFormat, r: Ranges = AK80_9):  # type: ignore[no-untyped-def]
    rows = np.zeros((1, 8), dtype=np.uint8)
    rows[0, :len(frame)] = np.frombuffer(frame, dtype=np.uint8)
    return decode_replies(rows, np.array([len(frame)]), np.array([FORMAT_CODES[fmt]],
                                                                  dtype=np.int8), r)


def test_six_byte_reply() -> None:
    # id 5, position count 0x8000 (just above 0), velocity 0x7FF, torque 0x800
    r = _decode(bytes([0x05, 0x80, 0x00, 0x7F, 0xF8, 0x00]), ReplyFormat.MIT6)
    assert int(r.id_byte[0]) == 5
    assert r.p[0] == pytest.approx(25.0 / 65535 * 0x8000 - 12.5, abs=1e-5)
    assert r.v[0] == pytest.approx(100.0 / 4095 * 0x7FF - 50.0, abs=1e-5)
    assert r.t[0] == pytest.approx(36.0 / 4095 * 0x800 - 18.0, abs=1e-5)
    assert int(r.status[0]) == -1 and np.isnan(r.temperature[0])


def test_damiao_reply_carries_state_and_both_temperatures() -> None:
    frame = bytes([0xA3, 0xFF, 0xFF, 0x00, 0x0F, 0xFF, 41, 57])
    dm = PRESETS["DM8009"]
    r = _decode(frame, ReplyFormat.DAMIAO, Ranges.symmetric(dm.position_max, dm.velocity_max,
                                                            dm.kp_max, dm.kd_max, dm.torque_max))
    assert int(r.status[0]) == 0xA  # overcurrent
    assert int(r.id_byte[0]) & 0xF == 3
    assert float(r.p[0]) == pytest.approx(12.5)
    assert float(r.v[0]) == pytest.approx(-45.0)
    assert float(r.t[0]) == pytest.approx(54.0)
    assert (r.mos_temperature[0], r.temperature[0]) == (41.0, 57.0)


def test_cubemars_reply_carries_temperature_and_error() -> None:
    r = _decode(bytes([0x02, 0x7F, 0xFF, 0x7F, 0xF7, 0xFF, 0xEC, 0x02]), ReplyFormat.CUBEMARS)
    assert int(r.status[0]) == 2  # over-current
    assert float(r.temperature[0]) == -20.0  # signed byte
    short = _decode(bytes([0x02, 0x7F, 0xFF, 0x7F, 0xF7, 0xFF]), ReplyFormat.CUBEMARS)
    assert int(short.status[0]) == -1  # the 6-byte form has no error byte


@pytest.mark.parametrize("fmt", list(ReplyFormat))
def test_replies_round_trip_within_one_count(fmt: ReplyFormat) -> None:
    rng = np.random.default_rng(3)
    n = 50
    r = Ranges.symmetric(12.5, 45.0, 500.0, 5.0, 54.0, n=n)
    p, v, t = rng.uniform(-12.5, 12.5, n), rng.uniform(-45, 45, n), rng.uniform(-54, 54, n)
    status = rng.integers(0, 15, n)
    temp = rng.integers(20, 90, n).astype(float)
    frames = encode_replies(np.arange(n), p, v, t, r, fmt, status, temp, temp + 1)
    assert frames.shape == (n, 6 if fmt is ReplyFormat.MIT6 else 8)
    rows = np.zeros((n, 8), dtype=np.uint8)
    rows[:, :frames.shape[1]] = frames
    back = decode_replies(rows, np.full(n, frames.shape[1]),
                          np.full(n, FORMAT_CODES[fmt], dtype=np.int8), r)
    assert np.all(np.abs(back.p - p) <= r.count("p") * 1.0001)
    assert np.all(np.abs(back.v - v) <= r.count("v") * 1.0001)
    assert np.all(np.abs(back.t - t) <= r.count("t") * 1.0001)
    if fmt is ReplyFormat.DAMIAO:
        assert back.status.tolist() == status.tolist()
        assert back.temperature.tolist() == temp.tolist()
        assert back.mos_temperature.tolist() == (temp + 1).tolist()
        assert (back.id_byte & 0xF).tolist() == (np.arange(n) & 0xF).tolist()
    elif fmt is ReplyFormat.CUBEMARS:
        assert back.status.tolist() == status.tolist()
        assert back.temperature.tolist() == temp.tolist()
    else:
        assert back.id_byte.tolist() == list(range(n))


@given(st.integers(min_value=1, max_value=30), st.integers(min_value=0, max_value=2**32 - 1))
def test_the_preallocated_whole_bus_decoder_agrees_with_decode_replies(n: int, seed: int) -> None:
    from bar.hardware.mit.codec import ReplyDecoder

    rng = np.random.default_rng(seed)
    formats = rng.integers(0, 3, n).astype(np.int8)
    r = Ranges.symmetric(rng.uniform(1, 20, n), rng.uniform(1, 60, n), 500.0, 5.0,
                         rng.uniform(5, 200, n), n=n)
    frames = rng.integers(0, 256, (n, 8)).astype(np.uint8)
    lengths = np.where(formats == 0, 6, np.where(rng.random(n) < 0.2, 6, 8)).astype(np.uint8)
    decoder = ReplyDecoder(formats, r)
    for _ in range(2):  # reused buffers give the same answer the second time
        mine = decoder.decode(frames, lengths)
        ref = decode_replies(frames, lengths, formats, r)
        for field in ("id_byte", "p", "v", "t", "status", "temperature", "mos_temperature"):
            np.testing.assert_array_equal(getattr(mine, field), getattr(ref, field),
                                          err_msg=field)
