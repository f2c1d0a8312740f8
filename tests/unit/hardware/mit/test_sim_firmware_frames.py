"""The simulated firmware's per-frame codec and channel: the codec's frames, to the bit.

The firmware decodes commands through lookup tables and encodes replies through
thresholds (``bar.hardware.mit.sim_codec``); these must be exactly what the vectorized
codec (``bar.hardware.mit.codec``) computes, for every preset, at the ends of every range,
at every count boundary, and for values beyond the range or not a number.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from bar.control.interfaces import DAMPING, EFFORT, POSITION, STIFFNESS, VELOCITY
from bar.control.limits import JointLimits
from bar.hardware.mit import MitCanHardwareSpec, SimulationSpec
from bar.hardware.mit.codec import (
    F32,
    FORMAT_CODES,
    Ranges,
    ReplyFormat,
    Special,
    decode_commands,
    encode_commands,
    encode_replies,
    float_to_uint,
    special_frame,
)
from bar.hardware.mit.motors import PRESETS
from bar.hardware.mit.sim_codec import ReplyCounts, tables_for
from bar.hardware.mit.sim_motors import SimulatedChannel
from bar.hardware.mit.socket_bus import CAN_EFF_FLAG


def ranges_of(name: str) -> Ranges:
    m = PRESETS[name]
    return Ranges.symmetric(m.position_max, m.velocity_max, m.kp_max, m.kd_max,
                            m.torque_max, n=1)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_reply_counts_are_float_to_uint_at_every_boundary_and_beyond(name: str) -> None:
    r = ranges_of(name)
    tb = tables_for(r, 0)
    counts = ReplyCounts()
    rng = np.random.default_rng(7)
    for limits, edges, bits, lo, hi in (
            (tb.p_limits, tb.p_thresholds, 16, r.p_min, r.p_max),
            (tb.v_limits, tb.v_thresholds, 12, r.v_min, r.v_max),
            (tb.t_limits, tb.t_thresholds, 12, r.t_min, r.t_max)):
        top = float(hi[0])
        finite = np.array([e for e in edges if np.isfinite(e)], dtype=F32)
        below = np.nextafter(finite, F32(-np.inf))  # the float32 just below each boundary
        x = np.concatenate([finite.astype(float), below.astype(float),
                            (finite.astype(float) + below.astype(float)) / 2,  # rounds either way
                            rng.uniform(-1.3 * top, 1.3 * top, 3000),
                            [np.nan, np.inf, -np.inf, 0.0, -0.0, top, -top, 1e300, -1e300]])
        with np.errstate(over="ignore"):  # ±1e300 becomes ±inf in float32, as it should
            want = float_to_uint(x, lo, hi, bits)
        got = np.array([counts.count(float(v), limits, edges) for v in x])
        assert np.array_equal(got, want), (bits, x[got != want][:5])


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_command_tables_are_decode_commands_for_every_count(name: str) -> None:
    r = ranges_of(name)
    tb = tables_for(r, 0)
    rng = np.random.default_rng(3)
    frames = rng.integers(0, 256, size=(2000, 8), dtype=np.uint8)
    frames[0], frames[1] = 0, 255
    want = decode_commands(frames, r.take(np.zeros(len(frames), dtype=np.intp)))
    for i, row in enumerate(frames):
        w = int.from_bytes(row.tobytes(), "big")
        assert tb.p[w >> 48] == want.p[i]
        assert tb.v[(w >> 36) & 0xFFF] == want.v[i]
        assert tb.kp[(w >> 24) & 0xFFF] == want.kp[i]
        assert tb.kd[(w >> 12) & 0xFFF] == want.kd[i]
        assert tb.t[w & 0xFFF] == want.t[i]


MODELS = ["DM8009", "AK80-9", "MINI_CHEETAH", "DM10010L", "AK70-10"]


def channel() -> SimulatedChannel:
    joints = [JointLimits(f"j{i}", -1.5, 1.5, 8.0, 10.0, 100.0, 2.0) for i in range(5)]
    spec = MitCanHardwareSpec.model_validate({"interface": "virtual", "motors": [
        {"joint": f"j{i}", "bus": "can0", "can_id": i + 1, "model": m}
        for i, m in enumerate(MODELS)]})
    motors, problems = spec.resolve(joints)
    assert not problems
    return SimulatedChannel("test", motors, [0.1, -0.2, 0.3, 0.0, 1.0], SimulationSpec())


def test_the_channel_latches_decoded_commands_and_answers_in_each_form() -> None:
    ch = channel()
    now = time.perf_counter()
    enter = special_frame(Special.ENTER_MOTOR_MODE)
    replies = ch.exchange([(i + 1, enter) for i in range(5)], now)
    assert [len(d) for _, d in replies] == [8, 8, 6, 8, 8]
    assert all(ch.enabled)
    cmd = np.array([[0.5, 1.0, 2.0, 30.0, 1.0], [-0.25, -2.0, -1.5, 10.0, 0.5],
                    [1.0, 0.0, 0.0, 5.0, 0.2], [0.0, 3.0, 4.0, 100.0, 2.0],
                    [-1.0, -1.0, 1.0, 20.0, 0.8]])
    frames, _ = encode_commands(cmd[:, POSITION], cmd[:, VELOCITY], cmd[:, STIFFNESS],
                                cmd[:, DAMPING], cmd[:, EFFORT], ch.map.ranges)
    batch = [(i + 1, frames[i].tobytes()) for i in range(5)]
    batch.append((1 | CAN_EFF_FLAG, frames[0].tobytes()))  # extended: no motor's
    batch.append((9, frames[0].tobytes()))                 # nobody's id
    replies = ch.exchange(batch, now + 0.002)
    assert [rid for rid, _ in replies] == ch.reply_ids
    want = decode_commands(frames, ch.map.ranges)
    for i in range(5):
        c = ch.cmd[i]
        assert c[POSITION] == float(want.p[i]) and c[VELOCITY] == float(want.v[i])
        assert c[STIFFNESS] == float(want.kp[i]) and c[DAMPING] == float(want.kd[i])
        assert c[EFFORT] == float(want.t[i])
    # Each reply is encode_replies' frame of the state it reports.
    p = np.array(ch.q) - np.array(ch.zero)
    for i, (fmt, (_, data)) in enumerate(zip(ch.fmt, replies, strict=True)):
        status = {ReplyFormat.DAMIAO: 1, ReplyFormat.CUBEMARS: 0}.get(fmt, 0)
        r = ch.map.ranges.take(np.array([i]))
        ref = encode_replies(np.array([ch.ids[i]]), p[i:i + 1], np.array(ch.dq[i:i + 1]),
                             np.array(ch.tau[i:i + 1]), r, fmt, np.array([status]),
                             np.array([30.0]), np.array([30.0]))
        assert data == ref[0].tobytes(), (fmt, data.hex(), ref[0].tobytes().hex())
    assert FORMAT_CODES[ReplyFormat.MIT6] == 0  # the 6-byte form is the one cut short


def test_clear_error_is_a_command_to_all_but_damiao() -> None:
    ch = channel()
    now = time.perf_counter()
    ch.exchange([(i + 1, special_frame(Special.ENTER_MOTOR_MODE)) for i in range(5)], now)
    ch.motors[0].set_error(0xA)
    clear = special_frame(Special.CLEAR_ERROR)
    ch.exchange([(1, clear), (2, clear)], now + 0.001)
    assert ch.error[0] == 0 and not ch.enabled[0]       # Damiao: cleared, still disabled
    want = decode_commands(np.frombuffer(clear, np.uint8).reshape(1, 8),
                           ch.map.ranges.take(np.array([1])))
    assert ch.cmd[1][POSITION] == float(want.p[0]) and ch.cmd[1][EFFORT] == float(want.t[0])
