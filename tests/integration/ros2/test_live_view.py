"""`bar sim --live`: a Foxglove WebSocket client sees the recording's channels — ROS 2 types,
/tf, the 3D scene — and receives their messages."""

from __future__ import annotations

import base64
import json
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("foxglove", reason="needs the live extra: pip install 'bar[live]'")
pytest.importorskip("mcap_ros2", reason="ROS 2 channels need the ros2 extra: 'bar[ros2]'")
pytest.importorskip("websockets.sync.client")

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from loopback import free_port
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from bar.config import load_config

sync_client = pytest.importorskip("websockets.sync.client")

ROOT = Path(__file__).resolve().parents[3]
BAR = [sys.executable, "-m", "bar.cli.main"]
MESSAGE_DATA = 0x01


def _connect(port: int, sim: subprocess.Popen[str]) -> Any:
    deadline = time.monotonic() + 90
    while True:
        try:
            return sync_client.connect(f"ws://127.0.0.1:{port}",
                                       subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"],
                                       open_timeout=5, max_size=None)
        except OSError:
            assert sim.poll() is None, sim.communicate()[0]
            assert time.monotonic() < deadline, "the live server never listened"
            time.sleep(0.3)


def _decoder(channel: dict[str, Any]) -> Any:
    """Decode a channel's messages from what its advertisement says, as Foxglove does."""
    if channel["encoding"] == "cdr":
        assert channel["schemaEncoding"] == "ros2msg"
        schema = Schema(id=channel["id"], name=channel["schemaName"], encoding="ros2msg",
                        data=channel["schema"].encode())
        return DecoderFactory().decoder_for("cdr", schema)
    if channel["encoding"] == "protobuf":
        files = descriptor_pb2.FileDescriptorSet.FromString(base64.b64decode(channel["schema"]))
        pool = descriptor_pool.DescriptorPool()
        for f in files.file:
            pool.Add(f)
        cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(channel["schemaName"]))
        return cls.FromString
    return json.loads


def test_a_foxglove_client_gets_ros2_channels_tf_and_the_scene() -> None:
    port = free_port()
    sim = subprocess.Popen([*BAR, "sim", "configs/bar_lite.yaml", "--live", "--live-port",
                            str(port), "--realtime", "--quiet", "--script", "1.0:damp,170:quit"],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        with _connect(port, sim) as ws:
            channels: dict[str, dict[str, Any]] = {}
            info: dict[str, Any] = {}
            while "/robot_scene" not in channels or "/control_mode" not in channels:
                frame = json.loads(ws.recv(timeout=30))
                if frame["op"] == "serverInfo":
                    info = frame
                elif frame["op"] == "advertise":
                    channels.update({c["topic"]: c for c in frame["channels"]})
            assert str(info.get("name", "")).startswith("bar bar_lite")
            kinds = {t: (c["encoding"], c["schemaName"]) for t, c in channels.items()}
            assert kinds["/lite/joint_states"] == ("cdr", "sensor_msgs/msg/JointState")
            assert kinds["/imu/data"] == ("cdr", "sensor_msgs/msg/Imu")
            assert kinds["/control_mode"] == ("cdr", "std_msgs/msg/String")
            assert kinds["/tf"] == kinds["/tf_static"] == ("cdr", "tf2_msgs/msg/TFMessage")
            assert kinds["/robot_scene"] == ("protobuf", "foxglove.SceneUpdate")
            assert kinds["/safety_status"] == ("json", "bar_msgs/SafetyStatus")
            wanted = ("/control_mode", "/tf", "/tf_static", "/robot_scene", "/lite/joint_states")
            by_sub = {i: channels[t] for i, t in enumerate(wanted)}
            decoders = {i: _decoder(c) for i, c in by_sub.items()}
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": i, "channelId": c["id"]} for i, c in by_sub.items()]}))
            got: dict[str, list[Any]] = {t: [] for t in wanted}
            end = time.monotonic() + 90
            while time.monotonic() < end:
                frame = ws.recv(timeout=30)
                if isinstance(frame, bytes) and frame[0] == MESSAGE_DATA:
                    sub, log_time = struct.unpack_from("<IQ", frame, 1)
                    assert log_time > 1_600_000_000 * 10**9
                    got[by_sub[sub]["topic"]].append(decoders[sub](frame[13:]))
                modes = [json.loads(m.data)["mode"] for m in got["/control_mode"]]
                if "damping" in modes and all(got.values()):
                    break
            assert modes[0] == "zero_torque" and "damping" in modes
            assert all(got.values()), {t: len(v) for t, v in got.items()}
            bodies = {t.child_frame_id for m in (got["/tf"][-1], got["/tf_static"][0])
                      for t in m.transforms}
            assert {"pelvis", "left_hip_pitch_link", "stand"} <= bodies
            scene = got["/robot_scene"][0]
            assert {"pelvis", "world"} <= {e.id for e in scene.entities}
            assert all(e.frame_id == e.id and e.frame_locked for e in scene.entities)
            joints = load_config(ROOT / "configs/bar_lite.yaml").robot.joint_names
            assert list(got["/lite/joint_states"][0].name) == list(joints)
    finally:
        sim.terminate()
        sim.communicate(timeout=60)
