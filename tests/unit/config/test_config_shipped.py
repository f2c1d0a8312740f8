"""The shipped robot file and its ROS 2 twin are valid and carry the seed's values."""

from __future__ import annotations

import pytest

from bar.config import LoadedConfig, check_file, load_config
from bar.controllers import (
    DampingParams,
    RemotePolicyParams,
    RLPolicyParams,
    StandbyParams,
    ZeroTorqueParams,
)

from .helpers import BAR_LITE, BAR_LITE_ROS2, JOINTS, ROS2_ROBOT

ARM = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow", "wrist_roll")
FALLBACKS = {
    "joint_state_broadcaster": [],
    "zero_torque_controller": [],
    "damping_controller": ["zero_torque_controller"],
    "standby_controller": ["damping_controller"],
    "rl_policy_controller": ["damping_controller"],
    "remote_policy_controller": ["damping_controller"],
}
TYPES = {
    "joint_state_broadcaster": "bar/JointStateBroadcaster",
    "zero_torque_controller": "bar/ZeroTorqueController",
    "damping_controller": "bar/DampingController",
    "standby_controller": "bar/StandbyController",
    "rl_policy_controller": "bar/RLPolicyController",
    "remote_policy_controller": "bar/RemotePolicyController",
}


@pytest.fixture(scope="module")
def bar_lite() -> LoadedConfig:
    return load_config(BAR_LITE)


@pytest.fixture(scope="module")
def bar_lite_ros2() -> LoadedConfig:
    return load_config(ROS2_ROBOT)


@pytest.mark.parametrize("path", [BAR_LITE, ROS2_ROBOT, BAR_LITE_ROS2], ids=lambda p: p.name)
def test_shipped_config_has_no_problems(path):
    _, problems = check_file(path)
    assert problems == [], "\n".join(map(str, problems))


def test_robot_has_the_23_joints_in_command_order(bar_lite):
    assert bar_lite.robot.name == "bar_lite"
    assert bar_lite.robot.joint_names == JOINTS


def test_every_controller_claims_the_robot_joints_in_command_order(bar_lite):
    for name, params in bar_lite.params.items():
        if name != "joint_state_broadcaster":
            assert params.joints == JOINTS, name


def test_controller_manager_runs_at_500_hz_with_the_seed_types_and_fallbacks(bar_lite):
    cm = bar_lite.config.controller_manager
    assert cm.update_rate == 500
    assert {n: c.type for n, c in cm.controllers.items()} == TYPES
    assert {n: c.fallback_controllers for n, c in cm.controllers.items()} == FALLBACKS


def test_startup_activates_the_broadcaster_and_zero_torque(bar_lite):
    assert bar_lite.startup_controllers == ["joint_state_broadcaster", "zero_torque_controller"]


def test_damping_has_per_joint_values_and_the_seed_default_scalar(bar_lite):
    damping = bar_lite.params["damping_controller"]
    assert isinstance(damping, DampingParams)
    assert damping.damping == [3, 3, 3, 3, 1.5, 1.5] * 2 + [3] + [1, 1, 1, 1, 0.5] * 2
    assert damping.damping_scalar == 1.0


def test_zero_torque_takes_only_joints(bar_lite):
    assert isinstance(bar_lite.params["zero_torque_controller"], ZeroTorqueParams)


def test_standby_plays_zero_pose_then_piano_ready_over_two_2s_segments(bar_lite):
    standby = bar_lite.params["standby_controller"]
    assert isinstance(standby, StandbyParams)
    assert standby.segment_durations == [2.0, 2.0]
    poses = standby.poses()
    assert sorted(poses) == ["pose_segment_0", "pose_segment_1"]
    assert poses["pose_segment_0"] == [0.0] * 23
    ready = dict(zip(JOINTS, poses["pose_segment_1"], strict=True))
    assert [ready[f"left_{j}"] for j in ARM] == [-0.6, 0.25, 0.0, 1.2, 0.2]
    assert all(ready[j] == 0.0 for j in JOINTS[:13]), "legs and waist stay at zero"


def test_piano_ready_pose_is_mirror_symmetric(bar_lite):
    """Pitch (and the elbow) is the same left and right; roll and yaw change sign."""
    ready = dict(zip(JOINTS, bar_lite.params["standby_controller"].poses()["pose_segment_1"],
                     strict=True))
    for joint in ARM:
        left, right = ready[f"left_{joint}"], ready[f"right_{joint}"]
        if "roll" in joint or "yaw" in joint:
            assert right == -left, joint
        else:
            assert right == left, joint


def test_standby_target_gains_are_per_joint(bar_lite):
    standby = bar_lite.params["standby_controller"]
    assert standby.target_stiffness == [100, 100, 80, 120, 40, 40] * 2 + [100] + [
        80, 60, 40, 50, 15] * 2
    assert standby.target_damping == [4, 4, 3, 5, 2, 2] * 2 + [4] + [2, 2, 1.5, 1.5, 0.5] * 2


def test_rl_policy_runs_the_demo_policy_around_the_piano_ready_pose(bar_lite):
    rl = bar_lite.params["rl_policy_controller"]
    assert isinstance(rl, RLPolicyParams)
    assert rl.default_joint_position == bar_lite.params["standby_controller"].poses()[
        "pose_segment_1"]
    assert rl.action_scale == [0.25] * 23
    assert (rl.observation_dim, rl.action_dim) == (48, 23)
    assert rl.policy == "policies/demo_arm_swing.onnx"
    assert rl.imu_topic == "/imu/data"


def test_remote_policy_uses_the_seed_defaults(bar_lite):
    remote = bar_lite.params["remote_policy_controller"]
    assert isinstance(remote, RemotePolicyParams)
    assert remote.stale_command_policy == "passive"
    assert remote.stale_command_timeout_ms == 100


def test_ros2_parameter_file_gives_the_same_controllers_as_the_robot_file(
    bar_lite, bar_lite_ros2
):
    assert bar_lite_ros2.params == bar_lite.params
    ros_cm, cm = bar_lite_ros2.config.controller_manager, bar_lite.config.controller_manager
    assert ros_cm.update_rate == cm.update_rate
    assert {n: (c.type, c.fallback_controllers) for n, c in ros_cm.controllers.items()} == {
        n: (c.type, c.fallback_controllers) for n, c in cm.controllers.items()
    }
    assert bar_lite_ros2.startup_controllers == bar_lite.startup_controllers
    assert bar_lite_ros2.robot == bar_lite.robot


def test_ros2_parameter_file_positions_point_into_the_ros_file(bar_lite_ros2):
    where = bar_lite_ros2.positions.lookup(
        ("controller_manager", "controllers", "standby_controller", "params", "pose_segment_1")
    )
    assert where.file.endswith("configs/bar_lite_controllers.yaml")
    text = BAR_LITE_ROS2.read_text(encoding="utf-8").splitlines()
    assert text[where.line - 1].lstrip().startswith("pose_segment_1:")
