"""holosoma_inference's real G1/T1 locomotion policies read, check and step in bar."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bar.cli.main import main
from bar.policy.engine import PolicyEngine, load_metadata
from bar.policy.holosoma import G1_29DOF_JOINTS, T1_29DOF_JOINTS
from bar.policy.onnx_model import OnnxPolicyModel

from .real_policies import G1_DANCE, G1_FASTSAC, G1_PPO, T1_FASTSAC, T1_PPO


@pytest.mark.parametrize("name", [G1_PPO, G1_FASTSAC])
def test_holosoma_g1_loco_policy_reads_with_holosoma_inference_layout(
        holosoma_models: Path, name: str) -> None:
    reading = load_metadata(holosoma_models / name)
    meta = reading.metadata
    assert reading.source == "holosoma" and meta is not None
    assert tuple(meta.joint_names) == G1_29DOF_JOINTS
    assert meta.policy_dt == pytest.approx(0.02)
    assert meta.action_scale == [0.25] * 29
    assert meta.default_joint_position[3] == pytest.approx(0.669)  # left knee
    assert meta.stiffness[1] == pytest.approx(99.098427777)  # from the file's kp
    assert reading.where["stiffness"] == "JSON key kp"
    assert meta.command_ranges == {"lin_vel_x": (-1.0, 1.0), "lin_vel_y": (-1.0, 1.0),
                                   "ang_vel_z": (-1.0, 1.0)}
    names = [t.name for t in meta.observations]
    assert names == ["last_action", "base_angular_velocity", "velocity_command",
                     "velocity_command", "foot_phase", "joint_position", "joint_velocity",
                     "projected_gravity", "foot_phase"]
    assert meta.observations[1].scale == 0.25 and meta.observations[6].scale == 0.05


@pytest.mark.parametrize("name", [T1_PPO, T1_FASTSAC])
def test_holosoma_t1_loco_policy_uses_the_t1_scales(holosoma_models: Path, name: str) -> None:
    meta = load_metadata(holosoma_models / name).metadata
    assert meta is not None and tuple(meta.joint_names) == T1_29DOF_JOINTS
    assert meta.observations[1].scale == 1.0 and meta.observations[6].scale == 0.1


@pytest.mark.parametrize("name", [G1_PPO, T1_PPO])
def test_holosoma_policy_packs_its_input_size_and_steps_finitely(
        holosoma_models: Path, name: str) -> None:
    path = holosoma_models / name
    meta = load_metadata(path).metadata
    assert meta is not None
    engine = PolicyEngine(meta, OnnxPolicyModel(path), meta.joint_names)
    assert engine.observation_dim == 100
    engine.reset()
    engine.set_state(np.asarray(meta.default_joint_position), np.zeros(29))
    engine.frame.velocity_command[:] = [0.5, 0.0, 0.0]
    target = engine.step(0.0)
    assert target is not None and np.all(np.isfinite(target))
    # Holding the default pose upright, a trained policy stays near it (< 0.6 rad per joint).
    assert np.max(np.abs(target - engine.target_default)) < 0.6


@pytest.mark.parametrize("name", [G1_PPO, G1_FASTSAC, T1_PPO, T1_FASTSAC])
def test_inspect_exits_0_for_a_holosoma_loco_policy(holosoma_models: Path, name: str,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["policy", "inspect", str(holosoma_models / name)]) == 0
    out = capsys.readouterr().out
    assert "metadata: holosoma" in out and "observations (100 values" in out


def test_inspect_exits_1_for_the_two_input_dance_policy_with_every_reason(
        holosoma_models: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["policy", "inspect", str(holosoma_models / G1_DANCE)]) == 1
    out = capsys.readouterr().out
    assert "the policy has 2 inputs (obs, time_step)" in out
    assert "observation layout is unknown" in out
    assert "joints (" not in out  # nothing is invented for it


def test_attach_converts_holosoma_keys_to_bar_metadata(holosoma_models: Path, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    meta_file = tmp_path / "meta.json"
    meta_file.write_text('{"policy_dt": 0.02}')
    out = tmp_path / "g1.onnx"
    assert main(["policy", "attach", str(holosoma_models / G1_PPO), "--metadata", str(meta_file),
                 "-o", str(out)]) == 0
    reading = load_metadata(out)
    assert reading.source == "bar.policy.v1"
    original = load_metadata(holosoma_models / G1_PPO).metadata
    assert reading.metadata == original
    assert "from holosoma metadata" in capsys.readouterr().out


def test_foot_phase_follows_holosoma_standing_and_walking(holosoma_models: Path) -> None:
    path = holosoma_models / G1_PPO
    meta = load_metadata(path).metadata
    assert meta is not None
    engine = PolicyEngine(meta, OnnxPolicyModel(path), meta.joint_names)
    packer = engine.packer
    engine.reset()
    out = packer.pack(engine.frame)[0]
    # Layout offsets: last_action 29, ang vel 3, yaw 1, lin 2 → cos_phase at 35; sin at 98.
    assert out[35:37] == pytest.approx([-1.0, -1.0])  # standing: both feet at π
    assert out[98:100] == pytest.approx([0.0, 0.0], abs=1e-6)
    engine.frame.velocity_command[:] = [0.5, 0.0, 0.0]
    out = packer.pack(engine.frame)[0]
    assert out[98:100] == pytest.approx([0.0, 0.0], abs=1e-6)  # restarts at [0, π]
    assert out[35:37] == pytest.approx([1.0, -1.0])
    out = packer.pack(engine.frame)[0]
    step = 2 * math.pi * 0.02  # 2π dt / gait_period 1 s
    assert out[98:100] == pytest.approx([math.sin(step), math.sin(math.pi + step)], abs=1e-6)
