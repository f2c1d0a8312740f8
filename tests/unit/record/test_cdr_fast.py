"""bar's precompiled CDR encoders write byte for byte what mcap-ros2-support's encoder writes.

Each generated message is encoded both ways: with :mod:`bar.record.cdr_fast` and with
mcap-ros2-support's own encoder from :func:`bar.record.ros2_types.ros2_message`'s dict.
The bytes must be equal, or both ways must raise the same kind of error (a stamp past
``int32 sec``, a Joy axis beyond float32). The fast bytes are then decoded with
mcap-ros2-support's decoder, and whole files written with them read back with
:func:`bar.record.read_recording`.
"""

from __future__ import annotations

import io
import math
import struct
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from bar.msgs import (
    ControlMode,
    DiagnosticArray,
    DiagnosticStatus,
    Header,
    Imu,
    JointState,
    Joy,
    Level,
    MITCommand,
    Twist,
)
from bar.record import read_recording
from bar.record.cdr_fast import Ros2Encoders
from bar.record.file import RecordingFile
from bar.record.frames import BodyFrames
from bar.record.ros2_msgdefs import MSGDEFS
from bar.record.ros2_types import (
    ROS2_TYPE_OF,
    TF_TYPE,
    CdrEncoders,
    imu_transform,
    ros2_message,
    tf_message,
)

GENERIC = CdrEncoders()
FAST = Ros2Encoders(GENERIC)
EXAMPLES = settings(deadline=None, max_examples=150, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow,
                                           HealthCheck.data_too_large])
SEC_LIMIT_NS = 2**31 * 1_000_000_000
"""The first epoch nanosecond whose seconds no longer fit builtin_interfaces/Time's int32."""

names = st.text(max_size=12)  # empty, ASCII, accents, CJK, emoji: whatever text is
floats = st.floats(allow_nan=True, allow_infinity=True)
vectors = st.lists(floats, max_size=9).map(lambda v: np.array(v, dtype=float))
epochs = st.one_of(
    st.sampled_from([0, 1, 999_999_999, 1_000_000_000, SEC_LIMIT_NS - 1, SEC_LIMIT_NS,
                     1_767_000_000_000_000_000]),
    st.integers(min_value=-10**12, max_value=SEC_LIMIT_NS + 10**12))
stamps = st.one_of(st.sampled_from([0.0, -1.0, 1e-9, 0.5e-9, 2.0**31, -2.0**31]),
                   st.floats(min_value=-1e10, max_value=1e10), floats)
headers = st.builds(Header, stamps, st.one_of(st.just(""), names))
quaternions = st.lists(floats, min_size=4, max_size=4).map(np.array)
triples = st.lists(floats, min_size=3, max_size=3).map(np.array)


def _both(fast: Any, generic: Any) -> bytes | None:
    """The bytes both ways give (equal), or None when both raised the same kind of error."""
    try:
        expected = generic()
    except (struct.error, ValueError, OverflowError, TypeError) as exc:
        with pytest.raises(type(exc)):
            fast()
        return None
    got = fast()
    assert got == expected
    return got


def _decode(ros_type: str, data: bytes) -> Any:
    decoder = DecoderFactory().decoder_for(
        "cdr", Schema(id=1, name=ros_type, encoding="ros2msg", data=MSGDEFS[ros_type].encode()))
    assert decoder is not None
    return decoder(data)


def _same_floats(decoded: list[float], sent: np.ndarray) -> None:
    assert np.asarray(decoded, dtype=float).tobytes() == sent.astype("<f8").tobytes()


def _message(msg: Any, epoch_ns: int) -> bytes | None:
    def generic() -> bytes:
        typed = ros2_message(msg, epoch_ns)
        assert typed is not None
        return GENERIC.encode(*typed)

    def fast() -> bytes:
        typed = FAST.message(msg, epoch_ns)
        assert typed is not None and typed[0] == ROS2_TYPE_OF[type(msg)]
        return typed[1]

    return _both(fast, generic)


@EXAMPLES
@given(headers, st.lists(names, max_size=8), vectors, vectors, vectors, epochs)
def test_joint_states_of_any_names_and_lengths_are_the_generic_bytes(
        header: Header, joint_names: list[str], position: np.ndarray, velocity: np.ndarray,
        effort: np.ndarray, epoch_ns: int) -> None:
    msg = JointState(header, joint_names, position, velocity, effort)
    data = _message(msg, epoch_ns)
    if data is not None:
        decoded = _decode("sensor_msgs/msg/JointState", data)
        assert decoded.name == joint_names
        assert decoded.header.frame_id == header.frame_id
        _same_floats(decoded.position, position)
        _same_floats(decoded.velocity, velocity)
        _same_floats(decoded.effort, effort)
    assert _message(msg, epoch_ns) == data  # again: from the cached names


@EXAMPLES
@given(headers, quaternions, triples, triples, epochs)
def test_imus_are_the_generic_bytes(header: Header, orientation: np.ndarray,
                                    angular: np.ndarray, linear: np.ndarray,
                                    epoch_ns: int) -> None:
    msg = Imu(header, orientation, angular, linear)
    data = _message(msg, epoch_ns)
    if data is not None:
        decoded = _decode("sensor_msgs/msg/Imu", data)
        assert decoded.header.frame_id == (header.frame_id or "imu_link")
        q = decoded.orientation
        _same_floats([q.w, q.x, q.y, q.z], orientation)
        assert decoded.orientation_covariance == [0.0] * 9
    imu_tf = _both(lambda: FAST.imu_transform(msg, epoch_ns),
                   lambda: GENERIC.encode(TF_TYPE,
                                          {"transforms": [imu_transform(msg, epoch_ns)]}))
    if imu_tf is not None:
        assert _decode(TF_TYPE, imu_tf).transforms[0].child_frame_id == \
            (header.frame_id or "imu_link")


@EXAMPLES
@given(triples, triples, headers, st.lists(floats, max_size=8),
       st.lists(st.integers(min_value=-2**33, max_value=2**33), max_size=8), epochs)
def test_twists_and_joys_are_the_generic_bytes(linear: np.ndarray, angular: np.ndarray,
                                               header: Header, axes: list[float],
                                               buttons: list[int], epoch_ns: int) -> None:
    _message(Twist(Header(), linear, angular), epoch_ns)
    _message(Joy(header, axes, buttons), epoch_ns)  # beyond float32 / int32: both raise


@EXAMPLES
@given(headers, names, names, floats, names, names, epochs)
def test_control_modes_are_the_generic_bytes(header: Header, state: str, controller: str,
                                             time_in_state: float, intent: str, reason: str,
                                             epoch_ns: int) -> None:
    data = _message(ControlMode(header, state, controller, time_in_state, intent, reason),
                    epoch_ns)
    if data is not None:
        assert '"mode":' in _decode("std_msgs/msg/String", data).data


statuses = st.builds(DiagnosticStatus, names, st.sampled_from(list(Level)), names,
                     st.dictionaries(names, st.one_of(floats, st.integers(), names),
                                     max_size=4))


@EXAMPLES
@given(headers, st.lists(statuses, max_size=4), epochs)
def test_diagnostic_arrays_are_the_generic_bytes(header: Header,
                                                 status: list[DiagnosticStatus],
                                                 epoch_ns: int) -> None:
    data = _message(DiagnosticArray(header, status), epoch_ns)
    if data is not None:
        decoded = _decode("diagnostic_msgs/msg/DiagnosticArray", data)
        assert [s.name for s in decoded.status] == [f"bar: {s.name}" for s in status]


pairs = st.lists(st.tuples(names, names), max_size=7)


@EXAMPLES
@given(pairs, epochs, st.data())
def test_tf_messages_of_any_frames_are_the_generic_bytes(frames: list[tuple[str, str]],
                                                         ns: int, data: st.DataObject) -> None:
    n = len(frames)
    translation = np.array(data.draw(st.lists(triples, min_size=n, max_size=n)),
                           dtype=float).reshape(n, 3)
    rotation = np.array(data.draw(st.lists(quaternions, min_size=n, max_size=n)),
                        dtype=float).reshape(n, 4)
    for _ in range(2):  # the second from the cached layout
        cdr = _both(lambda: FAST.transforms(frames, ns, translation, rotation),
                    lambda: GENERIC.encode(TF_TYPE, tf_message(frames, ns, translation,
                                                               rotation)))
    if cdr is not None:
        decoded = _decode(TF_TYPE, cdr)
        assert [(t.header.frame_id, t.child_frame_id) for t in decoded.transforms] == frames
        for t, p, q in zip(decoded.transforms, translation, rotation, strict=True):
            v, r = t.transform.translation, t.transform.rotation
            _same_floats([v.x, v.y, v.z, r.w, r.x, r.y, r.z], np.concatenate([p, q]))


MODEL = """
<mujoco>
  <worldbody>
    <body name="base">
      <freejoint/>
      <geom size="0.1"/>
      <body name="tête_ünïcode_長い名前">
        <joint type="hinge" axis="0 1 0"/>
        <geom size="0.05"/>
        <body name="a">
          <joint type="ball"/>
          <geom size="0.02"/>
        </body>
      </body>
      <body name="welded_sensor_mount_with_a_long_name"><geom size="0.01"/></body>
    </body>
    <body><joint type="slide"/><geom size="0.03"/></body>
  </worldbody>
</mujoco>
"""


def _write(path: Path, fast: bool, model: Any, data: Any) -> None:
    stream = path.open("wb")
    file = RecordingFile(stream, path, 1_767_000_000_000_000_000, {"robot": "t"},
                         model=model, scene=False, fast_cdr=fast)
    rng = np.random.default_rng(7)
    joints = ["hip", "knee_ü", ""]
    for i in range(50):
        t = i * 0.01
        data.qpos[:] = rng.normal(size=model.nq)
        mujoco.mj_normalizeQuat(model, data.qpos)
        mujoco.mj_kinematics(model, data)
        values = rng.normal(size=(3, 3))
        values[0, i % 3] = math.nan if i % 2 else math.inf
        file.message("/lite/joint_states", t, JointState(Header(t), joints, *values))
        file.message("/imu/data", t, Imu(Header(t), np.array([1.0, 0, 0, 0]),
                                         rng.normal(size=3), rng.normal(size=3)),
                     imu_tf=i == 0)
        file.message("/velocity_command", t, Twist(Header(t), rng.normal(size=3),
                                                   np.zeros(3)))
        file.message("/control_mode", t, ControlMode(Header(t), "DAMP", "damp", t))
        file.message("/lite/joint_commands", t, MITCommand(Header(t), joints,
                                                           *rng.normal(size=(5, 3))))
        file.bodies("/tf", t, data.xpos, data.xquat)
        if i == 0:
            file.bodies("/tf_static", t, data.xpos, data.xquat)
    file.finish()
    assert not file.error


def test_a_file_written_with_them_is_the_generic_file_and_reads_back(tmp_path: Path) -> None:
    model = mujoco.MjModel.from_xml_string(MODEL)
    data = mujoco.MjData(model)
    _write(tmp_path / "fast.mcap", True, model, data)
    _write(tmp_path / "generic.mcap", False, model, mujoco.MjData(model))
    assert (tmp_path / "fast.mcap").read_bytes() == (tmp_path / "generic.mcap").read_bytes()

    rows = read_recording(tmp_path / "fast.mcap")
    joints = rows["/lite/joint_states"]
    assert len(joints) == 50 and joints[0][1]["name"] == ["hip", "knee_ü", ""]
    assert math.isinf(joints[0][1]["position"][0]) and math.isnan(joints[1][1]["position"][1])
    assert len(rows["/imu/data"]) == 50 and len(rows["/tf"]) == 51  # one the IMU's frame
    assert rows["/tf"][0][1]["transforms"][0]["child_frame_id"] == "imu_link"
    frames = BodyFrames(model)
    tf = rows["/tf"][-1][1]["transforms"]
    assert [t["child_frame_id"] for t in tf] == [frames.names[b] for b in frames.moving]
    assert [t["child_frame_id"] for t in rows["/tf_static"][0][1]["transforms"]] == \
        ["welded_sensor_mount_with_a_long_name"]
    # The last /tf composes back to MuJoCo's world poses (frames of the last kinematics).
    world = {"world": (np.zeros(3), np.array([1.0, 0, 0, 0]))}
    for t in tf:
        p, q = world[t["header"]["frame_id"]]
        v, r = t["transform"]["translation"], t["transform"]["rotation"]
        rel = np.array([r["w"], r["x"], r["y"], r["z"]])
        moved = np.zeros(3)
        mujoco.mju_rotVecQuat(moved, np.array([v["x"], v["y"], v["z"]]), q)
        composed = np.zeros(4)
        mujoco.mju_mulQuat(composed, q, rel)
        world[t["child_frame_id"]] = (p + moved, composed)
    for b in frames.moving:
        p, q = world[frames.names[b]]
        assert np.allclose(p, data.xpos[b], atol=1e-9)
        assert np.allclose(np.abs(q @ data.xquat[b]), 1.0, atol=1e-9)
    with (tmp_path / "fast.mcap").open("rb") as stream:
        decoded = list(make_reader(stream, decoder_factories=[DecoderFactory()])
                       .iter_decoded_messages(topics=["/tf"]))
    assert len(decoded) == 51


def test_without_the_fast_encoders_the_generic_one_writes_every_type() -> None:
    generic_only = Ros2Encoders(GENERIC, fast=False)
    msg = JointState(Header(1.0), ["a"], np.ones(1), np.ones(1), np.ones(1))
    assert generic_only.message(msg, 0) == FAST.message(msg, 0)
    assert generic_only.message(MITCommand(), 0) is None  # no ROS 2 type: bar's JSON
    stream = io.BytesIO()
    assert RecordingFile(stream, "x.mcap", 0, {}, fast_cdr=False).typed
