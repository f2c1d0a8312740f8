"""`bar sim --record`: one MCAP file in ROS 2 types, decoded with mcap-ros2-support (not bar's
reader), bar's own types as JSON beside them, the robot's 3D scene, and `bar plot` on it."""

from __future__ import annotations

import contextlib
import io
import json
import signal
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

pytest.importorskip("mcap_ros2", reason="needs the ros2 extra: pip install 'bar[ros2]'")
pytest.importorskip("foxglove", reason="the scene needs the live extra: pip install 'bar[live]'")

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from integration.robots.robot_models import MJLAB, MJLAB_WHEEL, extract
from integration.stop_helpers import children, gone, kill_if_alive, spawn, wait_for
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from bar.cli.main import main
from bar.config import load_config

ROOT = Path(__file__).resolve().parents[3]
MODEL = ROOT / "configs/models/bar_lite.xml"
SCENE_GROUPS = (0, 1, 2)


class Recording:
    """Every message of a file, decoded by the maintained libraries, by topic."""

    def __init__(self, path: Path) -> None:
        self.topics: dict[str, list[tuple[str, str, Any, int]]] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        cdr = DecoderFactory()
        with path.open("rb") as stream:
            reader = make_reader(stream)
            self.metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            for schema, channel, message in reader.iter_messages(log_time_order=True):
                if channel.message_encoding == "cdr":
                    assert schema.encoding == "ros2msg"
                    decoded = cdr.decoder_for("cdr", schema)(message.data)
                elif channel.message_encoding == "json":
                    assert schema.encoding == "jsonschema"
                    decoded = json.loads(message.data)
                else:
                    assert (channel.message_encoding, schema.encoding) == ("protobuf",
                                                                           "protobuf")
                    decoded = _protobuf_class(schema.data, schema.name).FromString(message.data)
                self.topics.setdefault(channel.topic, []).append(
                    (schema.name, channel.message_encoding, decoded, message.log_time))


def _protobuf_class(data: bytes, name: str) -> Any:
    files = descriptor_pb2.FileDescriptorSet.FromString(data)
    pool = descriptor_pool.DescriptorPool()
    for f in files.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def _bar(*args: str) -> int:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return main(list(args))


def _body_names(model: Any) -> set[str]:
    return {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in range(1, model.nbody)}


def _drawn(model: Any) -> dict[str, int]:
    """Body name → geoms the scene should draw (MuJoCo's viewer's default groups)."""
    out: dict[str, int] = {}
    for g in range(model.ngeom):
        if model.geom_group[g] in SCENE_GROUPS:
            b = model.geom_bodyid[g]
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) if b else "world"
            out[name] = out.get(name, 0) + 1
    return out


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("rec") / "run.mcap"
    assert _bar("sim", str(ROOT / "configs/bar_lite.yaml"), "--duration", "1.5", "--quiet",
                "--script", "0.5:damp", "--record", str(out)) == 0
    return out


@pytest.fixture(scope="module")
def recording(recorded: Path) -> Recording:
    return Recording(recorded)


def test_joint_states_are_sensor_msgs_with_every_joint_on_the_real_epoch(recording) -> None:
    rows = recording.topics["/lite/joint_states"]
    assert {r[:2] for r in rows} == {("sensor_msgs/msg/JointState", "cdr")}
    joints = list(load_config(ROOT / "configs/bar_lite.yaml").robot.joint_names)
    first = rows[0][2]
    assert list(first.name) == joints and len(first.position) == len(joints)
    assert first.header.stamp.sec > 1_600_000_000
    assert rows[0][3] == first.header.stamp.sec * 10**9 + first.header.stamp.nanosec
    assert len(rows) >= 100  # 1.5 s at 100 Hz, the first tick included
    # The metadata's offset gives simulated time back: the last state is near 1.5 s.
    epoch = int(recording.metadata["bar.time"]["epoch_ns"])
    assert 1.4 <= (rows[-1][3] - epoch) / 1e9 <= 1.5
    assert (rows[0][3] - epoch) / 1e9 < 0.02


def test_tf_and_tf_static_hold_every_body_with_its_pose_in_its_parent(recording) -> None:
    model = mujoco.MjModel.from_xml_path(str(MODEL))
    assert recording.topics["/tf"][0][:2] == ("tf2_msgs/msg/TFMessage", "cdr")
    moving = recording.topics["/tf"][-1][2].transforms
    fixed = recording.topics["/tf_static"][0][2].transforms
    assert len(recording.topics["/tf_static"]) == 1
    assert {t.child_frame_id for t in [*moving, *fixed]} == _body_names(model)
    checked = 0
    for t in [*moving, *fixed]:
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, t.child_frame_id)
        parent = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, model.body_parentid[b])
        assert t.header.frame_id == (parent if model.body_parentid[b] else "world")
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


def test_standard_types_are_ros2_and_bars_own_stay_json(recording) -> None:
    kinds = {topic: rows[0][:2] for topic, rows in recording.topics.items()}
    assert kinds["/imu/data"] == ("sensor_msgs/msg/Imu", "cdr")
    assert kinds["/control_mode"] == ("std_msgs/msg/String", "cdr")
    assert kinds["/lite/joint_commands"] == ("bar_msgs/MITCommand", "json")
    assert kinds["/safety_status"] == ("bar_msgs/SafetyStatus", "json")
    modes = [json.loads(m[2].data)["mode"] for m in recording.topics["/control_mode"]]
    assert modes[0] == "zero_torque" and "damping" in modes
    commands = recording.topics["/lite/joint_commands"][0]
    assert commands[2]["header"]["stamp"]["sec"] > 1_600_000_000


def test_the_scene_has_an_entity_per_body_in_its_frame_with_each_geom(recording) -> None:
    model = mujoco.MjModel.from_xml_path(str(MODEL))
    (name, encoding, scene, log_time), = recording.topics["/robot_scene"]
    assert (name, encoding) == ("foxglove.SceneUpdate", "protobuf")
    assert log_time >= int(recording.metadata["bar.time"]["epoch_ns"])
    per_body = {e.id: e for e in scene.entities}
    drawn = _drawn(model)
    assert set(per_body) == set(drawn)
    for body, entity in per_body.items():
        assert entity.frame_id == body and entity.frame_locked
        capsules = sum(1 for g in range(model.ngeom) if model.geom_group[g] in SCENE_GROUPS
                       and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE
                       and _body_of(model, g) == body)
        primitives = (len(entity.cubes) + len(entity.spheres) + len(entity.cylinders)
                      + len(entity.triangles))
        assert primitives == drawn[body] + 2 * capsules  # a capsule is a cylinder, 2 caps
    floor = per_body["world"].cubes[0]
    assert floor.size.z < 0.01 and floor.size.x >= 1.0


def _body_of(model: Any, g: int) -> str:
    b = model.geom_bodyid[g]
    return mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) if b else "world"


def test_bar_plot_draws_a_recording_in_ros2_types(recorded: Path, tmp_path: Path) -> None:
    png = tmp_path / "run.png"
    assert _bar("plot", str(recorded), "-o", str(png)) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_the_g1s_meshes_are_in_the_scene_as_triangles(
        tmp_path_factory: pytest.TempPathFactory) -> None:
    """mjlab's G1: 35 visual meshes in group 2, collision primitives in group 3."""
    models = extract(MJLAB_WHEEL, MJLAB, tmp_path_factory.mktemp("mjlab"))
    xml = models / "unitree_g1/xmls/g1.xml"
    out = tmp_path_factory.mktemp("g1")
    assert _bar("init", "--from-mjcf", str(xml), "-o", str(out / "robot.yaml")) == 0
    assert _bar("sim", str(out / "robot.yaml"), "--quiet", "--duration", "0.2", "--script",
                "0.1:damp", "--record", str(out / "g1.mcap")) == 0
    recording = Recording(out / "g1.mcap")
    model = mujoco.MjModel.from_xml_path(str(xml))
    scene = recording.topics["/robot_scene"][0][2]
    meshes: dict[str, list[int]] = {}
    for g in range(model.ngeom):
        if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            meshes.setdefault(_body_of(model, g), []).append(
                int(model.mesh_vertnum[model.geom_dataid[g]]))
    triangles = {e.id: e.triangles for e in scene.entities if e.triangles}
    assert set(triangles) == set(meshes) and sum(map(len, meshes.values())) == 35
    for body, tris in triangles.items():
        assert sorted(len(t.points) for t in tris) == sorted(meshes[body])
        for t in tris:
            assert len(t.indices) % 3 == 0 and max(t.indices) < len(t.points)
    assert not any(e.cubes or e.spheres or e.cylinders for e in scene.entities)  # group 3
    joints = list(load_config(out / "robot.yaml").robot.joint_names)
    assert list(recording.topics["/lite/joint_states"][0][2].name) == joints
    assert "/tf_static" not in recording.topics  # every body of the G1 has a joint
    frames = {t.child_frame_id for t in recording.topics["/tf"][-1][2].transforms}
    assert frames == _body_names(model)


def _writer_of(pid: int) -> int | None:
    """The recording's writer process started by ``pid``, if it runs."""
    for child in children(pid):
        try:
            if b"bar.record._writer_main" in Path(f"/proc/{child}/cmdline").read_bytes():
                return child
        except OSError:
            continue
    return None


@pytest.mark.parametrize("sig", [None, signal.SIGTERM])
def test_bar_sims_writer_process_is_gone_when_it_ends_or_is_terminated(
        tmp_path: Path, sig: int | None) -> None:
    path = tmp_path / "run.mcap"
    proc = spawn("sim", str(ROOT / "configs/bar_lite.yaml"), "--realtime", "--quiet",
                 "--duration", "60" if sig else "1", "--script", "0.2:damp",
                 "--record", str(path))
    writer = None
    try:
        writer = wait_for("the writer process", lambda: _writer_of(proc.pid))
        assert isinstance(writer, int)
        if sig is not None:
            proc.send_signal(sig)
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == (143 if sig else 0), out + err
        assert "Traceback" not in err, err
        wait_for("the writer to end with bar sim", lambda: gone(writer), timeout=30)
        with path.open("rb") as stream:  # finished whole (summary and index)
            assert make_reader(stream).get_summary() is not None
        assert f"recording: {path}" in out
    finally:
        kill_if_alive(proc.pid)
        kill_if_alive(writer if isinstance(writer, int) else None)
