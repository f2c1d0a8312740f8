"""Every metadata reader, on ONNX files built here; bad keys are refused naming both sides."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from bar.policy.metadata import METADATA_KEY, PolicyMetadata
from bar.policy.policy_file import read_metadata
from bar.policy.readers import MJLAB_DEFAULT_POLICY_DT

from .policy_files import JOINTS, N, linear, metadata, save

MJLAB_JOINTS = "hip_pitch,knee,shoulder_roll,elbow"


def write(tmp_path: Path, props: dict[str, str], name: str = "p.onnx") -> Path:
    return save(linear(np.zeros((2 * N, N)), props=props), tmp_path / name)


def mjlab_props(**overrides: str) -> dict[str, str]:
    props = {
        "run_path": "team/project/run42",
        "joint_names": MJLAB_JOINTS,
        "default_joint_pos": "0.100,-0.600,0.250,1.200",
        "joint_stiffness": "100.000,80.000,40.000,15.000",
        "joint_damping": "4.000,3.000,1.500,0.500",
        "action_scale": "0.250,0.500,0.250,1.000",
        "observation_names": "base_ang_vel,projected_gravity,joint_pos,joint_vel,actions,command",
        "command_names": "twist",
    }
    props.update(overrides)
    return props


# ------------------------------------------------------------------------- bar key
def test_bar_key_round_trips_the_whole_schema(tmp_path: Path) -> None:
    meta = metadata(description="test policy", observations=[
        {"name": "joint_position", "scale": 2.0, "clip": 3.0, "history": 2},
        {"name": "last_action", "clip": [-1.0, 0.5]},
    ])
    reading = read_metadata(write(tmp_path, {METADATA_KEY: meta.to_json()}))
    assert reading.ok and reading.source == METADATA_KEY
    assert reading.metadata == meta
    assert reading.where["stiffness"] == METADATA_KEY


def test_bar_key_wins_over_other_exporters_keys_and_says_so(tmp_path: Path) -> None:
    props = {**mjlab_props(), METADATA_KEY: metadata().to_json()}
    reading = read_metadata(write(tmp_path, props))
    assert reading.source == METADATA_KEY
    assert any("other exporters" in n for n in reading.notes)


def test_a_newer_bar_schema_is_refused_by_name(tmp_path: Path) -> None:
    reading = read_metadata(write(tmp_path, {"bar.policy.v2": "{}"}))
    assert not reading.ok
    assert "bar.policy.v2 is a schema version this bar does not read" in reading.problems[0]


def test_bar_key_with_a_wrong_length_vector_names_both_sides(tmp_path: Path) -> None:
    data = json.loads(metadata().to_json())
    data["stiffness"] = [100.0, 80.0, 40.0]
    reading = read_metadata(write(tmp_path, {METADATA_KEY: json.dumps(data)}))
    assert reading.metadata is None
    assert "stiffness has 3 values; joint_names has 4" in reading.problems[0]


def test_bar_key_with_nan_is_refused(tmp_path: Path) -> None:
    data = json.loads(metadata().to_json())
    data["damping"][1] = float("nan")
    reading = read_metadata(write(tmp_path, {METADATA_KEY: json.dumps(data)}))
    assert reading.metadata is None
    assert "finite" in reading.problems[0]


def test_bar_key_that_is_not_json(tmp_path: Path) -> None:
    reading = read_metadata(write(tmp_path, {METADATA_KEY: "{joint_names: oops"}))
    assert "bar.policy.v1 is not valid JSON" in reading.problems[0]


# --------------------------------------------------------------------------- mjlab
def test_mjlab_comma_separated_keys(tmp_path: Path) -> None:
    reading = read_metadata(write(tmp_path, mjlab_props()))
    assert reading.ok, reading.problems
    meta = reading.metadata
    assert meta is not None and reading.source == "mjlab"
    assert meta.joint_names == list(JOINTS)
    assert meta.default_joint_position == [0.1, -0.6, 0.25, 1.2]
    assert meta.stiffness == [100.0, 80.0, 40.0, 15.0]
    assert meta.damping == [4.0, 3.0, 1.5, 0.5]
    assert meta.action_scale == [0.25, 0.5, 0.25, 1.0]
    assert [t.name for t in meta.observations] == [
        "base_angular_velocity", "projected_gravity", "joint_position", "joint_velocity",
        "last_action", "velocity_command"]
    assert reading.where["stiffness"] == "mjlab key joint_stiffness"


def test_mjlab_policy_dt_is_assumed_and_said_when_absent(tmp_path: Path) -> None:
    reading = read_metadata(write(tmp_path, mjlab_props()))
    assert reading.metadata is not None
    assert reading.metadata.policy_dt == MJLAB_DEFAULT_POLICY_DT
    assert reading.where["policy_dt"].startswith("assumed")
    assert any("policy_dt is not in the file" in n for n in reading.notes)


def test_mjlab_policy_dt_key_is_used_when_present(tmp_path: Path) -> None:
    reading = read_metadata(write(tmp_path, mjlab_props(policy_dt="0.01")))
    assert reading.metadata is not None and reading.metadata.policy_dt == 0.01
    assert reading.where["policy_dt"] == "mjlab key policy_dt"


def test_mjlab_single_action_scale_applies_to_every_joint(tmp_path: Path) -> None:
    reading = read_metadata(write(tmp_path, mjlab_props(action_scale="0.5")))
    assert reading.metadata is not None and reading.metadata.action_scale == [0.5] * N


@pytest.mark.parametrize("key", ["default_joint_pos", "joint_stiffness", "joint_damping",
                                 "action_scale"])
def test_mjlab_key_with_the_wrong_length_names_both_sides(tmp_path: Path, key: str) -> None:
    reading = read_metadata(write(tmp_path, mjlab_props(**{key: "1.0,2.0,3.0,4.0,5.0"})))
    assert reading.metadata is None
    assert f"mjlab key {key} has 5 values; joint_names has 4" in reading.problems


def test_mjlab_key_with_nan_is_refused(tmp_path: Path) -> None:
    reading = read_metadata(write(tmp_path, mjlab_props(joint_damping="4,nan,1.5,0.5")))
    assert "mjlab key joint_damping holds non-finite values at [1]" in reading.problems


def test_mjlab_key_that_is_not_numbers(tmp_path: Path) -> None:
    reading = read_metadata(write(tmp_path, mjlab_props(joint_stiffness="100,eighty,40,15")))
    assert "mjlab key joint_stiffness: item 1 ('eighty') is not a number" in reading.problems


def test_mjlab_missing_observation_names_is_a_problem(tmp_path: Path) -> None:
    props = mjlab_props()
    del props["observation_names"]
    reading = read_metadata(write(tmp_path, props))
    assert any("observation_names is missing" in p for p in reading.problems)


def test_mjlab_unknown_observation_keeps_its_name_and_is_noted(tmp_path: Path) -> None:
    props = mjlab_props(observation_names="height_scan,joint_pos")
    reading = read_metadata(write(tmp_path, props))
    assert reading.metadata is not None
    assert [t.name for t in reading.metadata.observations] == ["height_scan", "joint_position"]
    assert any("'height_scan' has no bar equivalent" in n for n in reading.notes)


def test_mjlab_motion_command_is_a_reference_motion_with_velocity(tmp_path: Path) -> None:
    reading = read_metadata(write(tmp_path, mjlab_props(observation_names="command,joint_pos",
                                                        command_names="motion")))
    assert reading.metadata is not None
    term = reading.metadata.observations[0]
    assert term.name == "reference_motion" and term.params == {"include_velocity": True}


# ---------------------------------------------------------------------------- json
def json_props(**overrides: object) -> dict[str, str]:
    values: dict[str, object] = {
        "dof_names": list(JOINTS),
        "kp": [100, 80, 40, 15],
        "kd": [4, 3, 1.5, 0.5],
        "default_dof_pos": [0.1, -0.6, 0.25, 1.2],
        "action_scale": 0.25,
        "policy_dt": 0.02,
        "observation_names": ["joint_pos", "actions"],
    }
    values.update(overrides)
    return {k: json.dumps(v) for k, v in values.items()}


def test_json_valued_keys(tmp_path: Path) -> None:
    reading = read_metadata(write(tmp_path, json_props()))
    assert reading.ok, reading.problems
    meta = reading.metadata
    assert meta is not None and reading.source == "json"
    assert meta.stiffness == [100.0, 80.0, 40.0, 15.0]
    assert meta.damping == [4.0, 3.0, 1.5, 0.5]
    assert meta.action_scale == [0.25] * N
    assert meta.policy_dt == 0.02
    assert reading.where["stiffness"] == "JSON key kp"


def test_json_gains_may_be_given_per_joint_name(tmp_path: Path) -> None:
    kp = {"elbow": 15, "knee": 80, "hip_pitch": 100, "shoulder_roll": 40}
    reading = read_metadata(write(tmp_path, json_props(kp=kp)))
    assert reading.metadata is not None and reading.metadata.stiffness == [100, 80, 40, 15]


def test_json_key_with_the_wrong_length_names_both_sides(tmp_path: Path) -> None:
    reading = read_metadata(write(tmp_path, json_props(kd=[4, 3, 1.5])))
    assert "JSON key kd has 3 values; joint_names has 4" in reading.problems


def test_json_key_that_is_not_json(tmp_path: Path) -> None:
    props = json_props()
    props["kp"] = "[100, 80,"
    reading = read_metadata(write(tmp_path, props))
    assert any(p.startswith("JSON key kp is not valid JSON") for p in reading.problems)


def test_json_without_policy_dt_is_refused(tmp_path: Path) -> None:
    props = json_props()
    del props["policy_dt"]
    reading = read_metadata(write(tmp_path, props))
    assert any("no policy_dt key" in p for p in reading.problems)


def test_a_file_without_any_metadata_says_what_it_looked_for(tmp_path: Path) -> None:
    reading = read_metadata(write(tmp_path, {"producer": "someone"}))
    assert not reading.ok
    assert "no policy metadata found" in reading.problems[0]
    assert "bar policy attach" in reading.problems[0]


def test_readers_agree_on_the_same_policy(tmp_path: Path) -> None:
    from_mjlab = read_metadata(write(tmp_path, mjlab_props(
        observation_names="joint_pos,actions", policy_dt="0.02"), "a.onnx")).metadata
    from_json = read_metadata(write(tmp_path, json_props(
        action_scale=[0.25, 0.5, 0.25, 1.0]), "b.onnx")).metadata
    assert isinstance(from_mjlab, PolicyMetadata) and isinstance(from_json, PolicyMetadata)
    assert from_mjlab.model_dump() == from_json.model_dump()
