"""`bar sim --live`: a Foxglove WebSocket client sees the channels and receives messages."""

from __future__ import annotations

import json
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("foxglove", reason="needs the live extra: pip install 'bar[live]'")
sync_client = pytest.importorskip("websockets.sync.client")

ROOT = Path(__file__).resolve().parents[3]
BAR = [sys.executable, "-m", "bar.cli.main"]
MESSAGE_DATA = 0x01


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_a_foxglove_client_gets_the_channels_and_control_mode_messages() -> None:
    port = _free_port()
    sim = subprocess.Popen([*BAR, "sim", "configs/bar_lite.yaml", "--live", "--live-port",
                            str(port), "--realtime", "--quiet", "--script", "1.0:damp,170:quit"],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        deadline = time.monotonic() + 90
        while True:
            try:
                ws = sync_client.connect(f"ws://127.0.0.1:{port}",
                                         subprotocols=["foxglove.sdk.v1",
                                                       "foxglove.websocket.v1"],
                                         open_timeout=5)
                break
            except OSError:
                assert sim.poll() is None, sim.communicate()[0]
                assert time.monotonic() < deadline, "the live server never listened"
                time.sleep(0.3)
        with ws:
            channels: dict[str, dict[str, object]] = {}
            info: dict[str, object] = {}
            while "/control_mode" not in channels:
                frame = json.loads(ws.recv(timeout=30))
                if frame["op"] == "serverInfo":
                    info = frame
                elif frame["op"] == "advertise":
                    channels.update({c["topic"]: c for c in frame["channels"]})
            assert str(info.get("name", "")).startswith("bar bar_lite")
            assert {"/lite/joint_states", "/imu/data", "/control_mode",
                    "/safety_status"} <= set(channels)
            mode = channels["/control_mode"]
            assert (mode["encoding"], mode["schemaName"]) == ("json", "bar_msgs/ControlMode")
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": 7, "channelId": mode["id"]}]}))
            states: list[str] = []
            end = time.monotonic() + 60
            while "damping" not in states and time.monotonic() < end:
                frame = ws.recv(timeout=30)
                if isinstance(frame, bytes) and frame[0] == MESSAGE_DATA:
                    sub, log_time = struct.unpack_from("<IQ", frame, 1)
                    assert sub == 7 and log_time > 1_600_000_000 * 10**9
                    states.append(json.loads(frame[13:])["state"])
            assert states[0] == "zero_torque" and "damping" in states
    finally:
        sim.terminate()
        sim.communicate(timeout=60)
