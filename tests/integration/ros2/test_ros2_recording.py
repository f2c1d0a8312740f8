"""`bar sim --record-ros2`: a recording in ROS 2 types, decoded with mcap-ros2-support."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

pytest.importorskip("mcap_ros2", reason="needs the ros2 extra: pip install 'bar[ros2]'")

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from bar.cli.main import main
from bar.config import load_config

ROOT = Path(__file__).resolve().parents[3]
MODEL = ROOT / "configs/models/bar_lite.xml"
Topics = dict[str, list[tuple[object, object, int]]]


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Topics:
    out = tmp_path_factory.mktemp("rec") / "run.mcap"
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        code = main(["sim", str(ROOT / "configs/bar_lite.yaml"), "--duration", "2", "--quiet",
                     "--script", "0.5:damp", "--record-ros2", str(out)])
    assert code == 0
    topics: Topics = {}
    with out.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert (schema.encoding, channel.message_encoding) == ("ros2msg", "cdr")
            topics.setdefault(channel.topic, []).append((schema.name, decoded, message.log_time))
    return topics


def test_joint_states_are_sensor_msgs_with_every_joint_on_the_real_epoch(recording) -> None:
    rows = recording["/lite/joint_states"]
    assert {r[0] for r in rows} == {"sensor_msgs/msg/JointState"}
    joints = list(load_config(ROOT / "configs/bar_lite.yaml").robot.joint_names)
    first = rows[0][1]
    assert list(first.name) == joints and len(first.position) == len(joints)
    assert first.header.stamp.sec > 1_600_000_000
    assert rows[0][2] == first.header.stamp.sec * 10**9 + first.header.stamp.nanosec
    assert len(rows) >= 150  # 2 s at 100 Hz, the first tick included


def test_tf_and_tf_static_hold_every_body_with_its_pose_in_its_parent(recording) -> None:
    model = mujoco.MjModel.from_xml_path(str(MODEL))
    moving = recording["/tf"][-1][1].transforms
    fixed = recording["/tf_static"][0][1].transforms
    names = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(1, model.nbody)}
    assert {t.child_frame_id for t in [*moving, *fixed]} == names
    checked = 0
    for t in [*moving, *fixed]:
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, t.child_frame_id)
        parent = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.body_parentid[b])
        assert t.header.frame_id == parent
        q = t.transform.rotation
        assert np.isclose(q.w**2 + q.x**2 + q.y**2 + q.z**2, 1.0)
        hinge_at_origin = all(model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
                              and not model.jnt_pos[j].any()
                              for j in range(model.body_jntadr[b],
                                             model.body_jntadr[b] + model.body_jntnum[b]))
        if hinge_at_origin:  # a hinge turns the body about its origin: the offset stays
            tr = t.transform.translation
            np.testing.assert_allclose([tr.x, tr.y, tr.z], model.body_pos[b], atol=1e-9)
            checked += 1
    assert checked > 10


def test_control_mode_is_a_string_of_json_and_shows_the_damp(recording) -> None:
    modes = [json.loads(m[1].data)["mode"] for m in recording["/control_mode"]]
    assert modes[0] == "zero_torque" and "damping" in modes
    assert recording["/imu/data"][0][0] == "sensor_msgs/msg/Imu"
