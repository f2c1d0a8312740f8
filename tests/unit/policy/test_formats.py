"""unitree deploy.yaml, mjlab's exporter keys, and the terms those formats need."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bar.policy.deploy_yaml import read_deploy_yaml
from bar.policy.metadata import ObservationTermSpec
from bar.policy.policy_file import read_metadata
from bar.policy.terms import Frame, TermContext, build_term

from .policy_files import JOINTS, linear, save

# The layout of unitreerobotics/unitree_rl_mjlab
# deploy/robots/h2/config/policy/velocity/v0/params/deploy.yaml (rendered as
# scripts/export_deploy.py writes it), cut down to four joints.
DEPLOY_YAML = """\
joint_ids_map: [2, 0, 1, 3]
step_dt: 0.02
stiffness: [40, 100, 80, 15]
damping: [1.5, 4, 3, 0.5]
default_joint_pos: [0.25, 0.1, -0.6, 1.2]

commands:
  base_velocity:
    ranges:
      lin_vel_x: [-0.5, 1.0]
      lin_vel_y: [-0.5, 0.5]
      ang_vel_z: [-1.0, 1.0]
      heading: null
actions:
  JointPositionAction:
    clip: null
    joint_names: [.*]
    scale: [0.25, 0.5, 0.5, 1.0]
    offset: [0.3, 0.1, -0.6, 1.2]
    joint_ids: null
observations:
  base_ang_vel:
    params: {}
    clip: null
    scale: [0.25, 0.25, 0.25]
    history_length: 1
  projected_gravity:
    params: {}
    clip: null
    scale: [1.0, 1.0, 1.0]
    history_length: 1
  velocity_commands:
    params: {command_name: base_velocity}
    clip: null
    scale: [1.0, 1.0, 1.0]
    history_length: 1
  gait_phase:
    params: {period: 0.6}
    clip: null
    scale: [1.0, 1.0]
    history_length: 1
  joint_pos_rel:
    params: {}
    clip: [-5.0, 5.0]
    scale: [1.0, 1.0, 1.0, 1.0]
    history_length: 2
  joint_vel_rel:
    params: {}
    clip: null
    scale: [0.05, 0.05, 0.05, 0.05]
    history_length: 1
  last_action:
    params: {}
    clip: null
    scale: [1.0, 1.0, 1.0, 1.0]
    history_length: 1
"""
DEPLOY_OBS_DIM = 3 + 3 + 3 + 2 + 4 * 2 + 4 + 4


def test_deploy_yaml_names_joints_through_the_robots_order(tmp_path: Path) -> None:
    (tmp_path / "deploy.yaml").write_text(DEPLOY_YAML)
    reading = read_deploy_yaml(tmp_path / "deploy.yaml", JOINTS)
    assert reading.ok, reading.problems
    meta = reading.metadata
    assert meta is not None
    assert meta.joint_names == ["shoulder_roll", "hip_pitch", "knee", "elbow"]
    assert meta.stiffness == [40, 100, 80, 15] and meta.policy_dt == 0.02
    assert meta.action_offset == [0.3, 0.1, -0.6, 1.2]
    assert meta.command_ranges["lin_vel_x"] == (-0.5, 1.0)
    names = [t.name for t in meta.observations]
    assert names == ["base_angular_velocity", "projected_gravity", "velocity_command",
                     "gait_phase", "joint_position", "joint_velocity", "last_action"]
    assert meta.observations[0].scale == 0.25
    assert meta.observations[3].params == {"period_s": 0.6, "stand_below": 0.1}
    assert meta.observations[4].clip == (-5.0, 5.0) and meta.observations[4].history == 2


@pytest.mark.parametrize(("clip", "expected"), [
    ("[-1.5, 2.0]", [(-1.5, 2.0)] * 4),
    ("[[-1, 1], [-2, 2], [-3, 3], [-4, 4]]", [(-1, 1), (-2, 2), (-3, 3), (-4, 4)]),
    # IsaacLab's form (what class_to_dict writes for JointPositionActionCfg.clip): joint
    # patterns, first match wins, joints no pattern matches are not clipped.
    ("{.*_pitch: [-0.5, 0.5], knee: [0, 2]}", [None, (-0.5, 0.5), (0, 2), None]),
])
def test_deploy_yaml_action_clip_becomes_per_joint_bounds_in_policy_order(
        tmp_path: Path, clip: str, expected: list[tuple[float, float] | None]) -> None:
    text = DEPLOY_YAML.replace("    clip: null\n    joint_names",
                               f"    clip: {clip}\n    joint_names")
    (tmp_path / "deploy.yaml").write_text(text)
    reading = read_deploy_yaml(tmp_path / "deploy.yaml", JOINTS)
    assert reading.ok, reading.problems
    assert reading.metadata is not None
    assert reading.metadata.joint_names == ["shoulder_roll", "hip_pitch", "knee", "elbow"]
    assert reading.metadata.action_clip == expected


def test_deploy_yaml_beside_the_policy_is_read_with_the_robot_joints(tmp_path: Path) -> None:
    (tmp_path / "params").mkdir()
    (tmp_path / "params" / "deploy.yaml").write_text(DEPLOY_YAML)
    (tmp_path / "exported").mkdir()
    onnx_file = save(linear(np.zeros((DEPLOY_OBS_DIM, 4))), tmp_path / "exported" / "policy.onnx")
    without = read_metadata(onnx_file)
    assert not without.ok and "needs the robot file" in without.problems[0]
    reading = read_metadata(onnx_file, JOINTS)
    assert reading.ok and reading.source == "unitree deploy.yaml"


@pytest.mark.parametrize(("edit", "says"), [
    (("joint_ids_map: [2, 0, 1, 3]", "joint_ids_map: [2, 0, 1, 7]"), "the robot has 4 joints"),
    (("stiffness: [40, 100, 80, 15]", "stiffness: [40, 100, 80]"),
     "stiffness has 3 values; joint_names has 4"),
    (("joint_names: [.*]", "joint_names: [.*_pitch]"), "undriven"),
    (("    clip: null\n    joint_names", "    clip: [[-1, 1]]\n    joint_names"),
     "expected null, [low, high], one [low, high] per joint (4)"),
    (("    clip: null\n    joint_names", "    clip: {.*: [1, -1]}\n    joint_names"),
     "expected [low, high] with low < high"),
    (("params: {period: 0.6}", "params: {}"), "params.period is None"),
])
def test_deploy_yaml_problems_name_the_key(tmp_path: Path, edit: tuple[str, str],
                                           says: str) -> None:
    (tmp_path / "deploy.yaml").write_text(DEPLOY_YAML.replace(*edit))
    reading = read_deploy_yaml(tmp_path / "deploy.yaml", JOINTS)
    assert not reading.ok
    assert any(says in p for p in reading.problems), reading.problems


def test_mjlab_velocity_task_names_map_to_bar_terms(tmp_path: Path) -> None:
    # Keys as mjlab/rl/exporter_utils.py get_base_metadata writes them (mujocolab/mjlab);
    # observation names of its velocity task's policy group, in order.
    props = {"joint_names": ",".join(JOINTS), "default_joint_pos": "0.1,-0.6,0.25,1.2",
             "joint_stiffness": "100,80,40,15", "joint_damping": "4,3,1.5,0.5",
             "action_scale": "0.5",
             "observation_names": "base_lin_vel,base_ang_vel,projected_gravity,joint_pos,"
                                  "joint_vel,actions,velocity_commands",
             "command_names": "base_velocity"}
    reading = read_metadata(save(linear(np.zeros((24, 4)), props=props), tmp_path / "m.onnx"))
    assert reading.ok, reading.problems
    assert reading.metadata is not None
    assert [t.name for t in reading.metadata.observations] == [
        "base_linear_velocity", "base_angular_velocity", "projected_gravity", "joint_position",
        "joint_velocity", "last_action", "velocity_command"]


def test_mjlab_multi_command_expands_in_command_names_order(tmp_path: Path) -> None:
    props = {"joint_names": ",".join(JOINTS), "default_joint_pos": "0,0,0,0",
             "joint_stiffness": "1,1,1,1", "joint_damping": "1,1,1,1", "action_scale": "1",
             "observation_names": "command,joint_pos", "command_names": "twist,motion"}
    reading = read_metadata(save(linear(np.zeros((4, 4)), props=props), tmp_path / "m.onnx"))
    assert reading.metadata is not None
    assert [t.name for t in reading.metadata.observations] == [
        "velocity_command", "reference_motion", "joint_position"]


def _term(name: str, **params: object) -> tuple[object, Frame]:
    spec = ObservationTermSpec(name=name, params=dict(params))
    term = build_term(spec, TermContext(JOINTS, np.zeros(4), 0.02))
    return term, Frame.zeros(4)


def test_velocity_command_components_come_in_the_order_given() -> None:
    term, frame = _term("velocity_command", components=["yaw_rate", "vx"])
    frame.velocity_command[:] = [0.5, 0.2, -0.3]
    out = np.zeros(term.size)  # type: ignore[attr-defined]
    term.compute(frame, out)  # type: ignore[attr-defined]
    assert out.tolist() == [-0.3, 0.5]


def test_gait_phase_is_zero_while_standing_and_runs_while_walking() -> None:
    term, frame = _term("gait_phase", period_s=0.6, stand_below=0.1)
    out = np.zeros(2)
    frame.time = 0.15
    term.compute(frame, out)  # type: ignore[attr-defined]
    assert out.tolist() == [0.0, 0.0]
    frame.velocity_command[:] = [0.5, 0.0, 0.0]
    term.compute(frame, out)  # type: ignore[attr-defined]
    assert out == pytest.approx([math.sin(math.pi / 2), math.cos(math.pi / 2)])


def test_heading_is_the_base_yaw() -> None:
    term, frame = _term("heading")
    frame.orientation[:] = [math.cos(0.4), 0.0, 0.0, math.sin(0.4)]  # yaw 0.8 rad
    out = np.zeros(1)
    term.compute(frame, out)  # type: ignore[attr-defined]
    assert out[0] == pytest.approx(0.8)


def test_velocity_command_packs_straight_into_the_float32_input() -> None:
    from bar.policy.observation import ObservationPacker

    packer = ObservationPacker([ObservationTermSpec(name="velocity_command",
                                                    params={"components": ["vy", "vx"]})],
                               TermContext(JOINTS, np.zeros(4), 0.02))
    frame = Frame.zeros(4)
    frame.velocity_command[:] = [0.5, -0.25, 0.0]
    assert packer.pack(frame)[0].tolist() == [-0.25, 0.5]
