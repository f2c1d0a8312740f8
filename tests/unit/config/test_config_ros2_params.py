"""A ROS 2 parameter file of controllers: on its own, or named by a robot file.

Every problem inside it points into *that* file, with its line numbers and its key path
(``standby_controller.ros__parameters.pose_segment_1``), not bar's equivalent.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from bar.config import load_config

from .helpers import (
    SMALL_ROBOT,
    column_of,
    edit,
    line_after,
    line_of,
    only_problem,
    problems_in,
)

CM_ROS = "controller_manager.ros__parameters"
POSE_1 = "pose_segment_1: [0.0, 0.0, 0.0,"


@pytest.fixture
def robot_text(bar_lite_text: str) -> str:
    """bar_lite with its controllers in ``ctrl.yaml`` next to it."""
    head = bar_lite_text[: bar_lite_text.index("\ncontroller_manager:")]
    return head + "\ncontroller_manager:\n  ros2_parameters: ctrl.yaml\n"


@pytest.fixture
def with_robot(write, robot_text):
    """``with_robot(ros_text)`` → (robot path, ROS path), both written to tmp_path."""

    def _with_robot(ros_text: str) -> tuple[Path, Path]:
        return write(robot_text), write(ros_text, "ctrl.yaml")

    return _with_robot


def test_robot_file_naming_the_shipped_ros_file_is_valid(with_robot, ros2_text):
    robot, _ = with_robot(ros2_text)
    loaded = load_config(robot)
    assert sorted(loaded.params) == sorted(loaded.config.controller_manager.controllers)
    assert loaded.config.controller_manager.update_rate == 500


@pytest.mark.parametrize("through_robot", [False, True], ids=["standalone", "from-robot-file"])
def test_wrong_pose_length_points_into_the_ros_file(with_robot, ros2_text, through_robot):
    text = edit(ros2_text, POSE_1, "pose_segment_1: [0.0, 0.0,")
    robot, ros = with_robot(text)
    problem = only_problem(robot if through_robot else ros)
    assert problem.location.file == str(ros)
    assert problem.location.line == line_of(text, "pose_segment_1:")
    assert problem.location.column == column_of(text, "pose_segment_1:")
    assert problem.path == "standby_controller.ros__parameters.pose_segment_1"
    assert problem.message == "pose_segment_1 has 22 values; joints has 23"


@pytest.mark.parametrize("through_robot", [False, True], ids=["standalone", "from-robot-file"])
def test_unknown_type_in_the_manager_entry_points_at_it(with_robot, ros2_text, through_robot):
    text = edit(ros2_text, "type: bar/StandbyController", "type: bar/StandbyControler")
    robot, ros = with_robot(text)
    problem = only_problem(robot if through_robot else ros)
    assert (problem.location.file, problem.location.line) == (
        str(ros), line_of(text, "bar/StandbyControler")
    )
    assert problem.path == f"{CM_ROS}.standby_controller.type"
    assert "did you mean 'bar/StandbyController'?" in problem.message


@pytest.mark.parametrize("through_robot", [False, True], ids=["standalone", "from-robot-file"])
def test_undefined_fallback_points_at_the_manager_entry(with_robot, ros2_text, through_robot):
    text = edit(ros2_text, 'fallback_controllers: ["zero_torque_controller"]',
                'fallback_controllers: ["zero_torqe_controller"]')
    robot, ros = with_robot(text)
    problem = only_problem(robot if through_robot else ros)
    assert (problem.location.file, problem.location.line) == (
        str(ros), line_of(text, "zero_torqe_controller")
    )
    assert problem.path == f"{CM_ROS}.damping_controller.fallback_controllers[0]"
    assert problem.message.endswith("did you mean 'zero_torque_controller'?")


def test_joint_not_in_the_robot_points_into_the_ros_file(with_robot, ros2_text):
    text = edit(ros2_text, "damping_controller:\n  ros__parameters:\n    joints:\n"
                "      - left_hip_pitch\n",
                "damping_controller:\n  ros__parameters:\n    joints:\n      - left_hip_pich\n")
    robot, ros = with_robot(text)
    problem = only_problem(robot)
    assert (problem.location.file, problem.location.line) == (
        str(ros), line_of(text, "left_hip_pich")
    )
    assert problem.path == "damping_controller.ros__parameters.joints[0]"
    assert problem.message.endswith("did you mean 'left_hip_pitch'?")


def test_standalone_ros_file_cannot_check_joints_against_a_robot(with_robot, ros2_text):
    text = edit(ros2_text, "damping_controller:\n  ros__parameters:\n    joints:\n"
                "      - left_hip_pitch\n",
                "damping_controller:\n  ros__parameters:\n    joints:\n      - left_hip_pich\n")
    _, ros = with_robot(text)
    assert problems_in(ros) == []


def test_pose_and_stiffness_limits_are_checked_in_the_ros_file(with_robot, ros2_text):
    text = edit(ros2_text, "target_stiffness: [100.0,", "target_stiffness: [400.0,")
    text = edit(text, "-0.6, 0.25, 0.0, 1.2, 0.2,  -0.6, -0.25, 0.0, 1.2, -0.2]\n\nrl_",
                "-0.6, 0.25, 0.0, 3.2, 0.2,  -0.6, -0.25, 0.0, 1.2, -0.2]\n\nrl_")
    robot, ros = with_robot(text)
    problems = problems_in(robot)
    assert [(p.location.file, p.location.line, p.path) for p in problems] == [
        (str(ros), line_of(text, "target_stiffness: [400.0"),
         "standby_controller.ros__parameters.target_stiffness[0]"),
        (str(ros), line_of(text, "pose_segment_1:"),
         "standby_controller.ros__parameters.pose_segment_1[16]"),
    ]
    assert "exceeds its stiffness limit 300.0" in problems[0].message
    assert "left_elbow is outside its position limits [-0.2, 2.4]" in problems[1].message


def test_wrong_update_rate_names_the_ros_key(with_robot, ros2_text):
    text = edit(ros2_text, "update_rate: 500", "update_rate: fast")
    _, ros = with_robot(text)
    problem = only_problem(ros)
    assert (problem.location.line, problem.path) == (
        line_of(text, "update_rate"), f"{CM_ROS}.update_rate"
    )
    assert problem.message == "expected a number, got 'fast'"


def test_syntax_error_in_the_ros_file_points_into_it_not_at_the_robot_file(
    with_robot, ros2_text
):
    text = edit(ros2_text, "segment_durations: [2.0, 2.0]", "segment_durations: [2.0, 2.0")
    robot, ros = with_robot(text)
    problem = only_problem(robot)
    opened = line_of(text, "segment_durations:")
    assert problem.location.file == str(ros)
    assert problem.location.line == opened + 2, "found at the next key, past the comment"
    assert problem.message.startswith("not valid YAML: expected ',' or ']'")
    assert problem.message.endswith(f"(while parsing a flow sequence that starts at line {opened})")


def test_duplicate_key_in_the_ros_file_names_its_ros_path(with_robot, ros2_text):
    text = edit(ros2_text, "    stale_command_timeout_ms: 100\n",
                "    stale_command_timeout_ms: 100\n    stale_command_timeout_ms: 50\n")
    robot, ros = with_robot(text)
    problem = only_problem(robot)
    assert (problem.location.file, problem.location.line) == (
        str(ros), line_of(text, "stale_command_timeout_ms: 50")
    )
    assert problem.path == "remote_policy_controller.ros__parameters.stale_command_timeout_ms"


def test_missing_ros_file_is_reported_where_the_robot_file_names_it(write, robot_text):
    robot = write(robot_text)
    problem = only_problem(robot)
    assert problem.location.file == str(robot)
    assert problem.location.line == line_of(robot_text, "ros2_parameters")
    assert problem.path == "controller_manager.ros2_parameters"
    assert problem.message == f"cannot read {robot.parent / 'ctrl.yaml'}: No such file or directory"


def test_ros_file_path_is_relative_to_the_robot_file(tmp_path, robot_text, ros2_text):
    (tmp_path / "robots").mkdir()
    robot = tmp_path / "robots" / "robot.yaml"
    robot.write_text(robot_text.replace("ros2_parameters: ctrl.yaml",
                                        "ros2_parameters: ../params/ctrl.yaml"))
    (tmp_path / "params").mkdir()
    ros = tmp_path / "params" / "ctrl.yaml"
    ros.write_text(edit(ros2_text, "update_rate: 500", "update_rate: -1"))
    problem = only_problem(robot)
    assert problem.location.file == str(ros), "named without the ../ detour"
    assert problem.message == "must be at least 1, got -1"


def test_empty_ros_parameters_path_is_refused(write, robot_text):
    text = robot_text.replace("ros2_parameters: ctrl.yaml", "ros2_parameters: ''")
    problem = only_problem(write(text))
    assert problem.path == "controller_manager.ros2_parameters"
    assert problem.message == "is empty; give the path of a ROS 2 parameter file"


def test_ros_file_that_is_not_a_ros_file_is_one_problem(with_robot):
    robot, ros = with_robot("just: a mapping\n")
    problem = only_problem(robot)
    assert (problem.location.file, problem.location.line) == (str(ros), 1)
    assert problem.message == (
        "not a ROS 2 parameter file: expected controller_manager: ros__parameters:"
    )


def test_controllers_in_both_files_are_refused(with_robot, ros2_text, robot_text, write):
    _, _ = with_robot(ros2_text)
    text = robot_text + "  controllers:\n    x: {type: bar/ZeroTorqueController}\n"
    problems = problems_in(write(text))
    assert [(p.location.line, p.path, p.message) for p in problems][:1] == [
        (line_of(text, "  controllers:"), "controller_manager.controllers",
         "give controllers either here or in ros2_parameters, not both")
    ]


def test_manager_entry_without_type_says_type_is_missing(with_robot, ros2_text):
    text = edit(ros2_text, "      type: bar/StandbyController\n", "")
    _, ros = with_robot(text)
    problem = only_problem(ros)
    assert problem.location.line == line_after(text, "    update_rate", "standby_controller:")
    assert problem.path == f"{CM_ROS}.standby_controller.type"
    assert problem.message == "required, but missing"


def test_unknown_key_in_a_manager_entry_says_where_parameters_go(with_robot, ros2_text):
    text = edit(ros2_text, "      type: bar/StandbyController\n",
                "      type: bar/StandbyController\n      joints: []\n")
    _, ros = with_robot(text)
    problem = only_problem(ros)
    assert (problem.location.line, problem.path) == (
        line_of(text, "joints: []"), f"{CM_ROS}.standby_controller.joints"
    )
    assert problem.message == (
        "unknown key 'joints'; a controller entry takes only type and fallback_controllers "
        "(its parameters go under standby_controller: ros__parameters:)"
    )


def test_parameters_of_an_undeclared_controller_are_reported(with_robot, ros2_text):
    text = ros2_text + "\nwave_controller:\n  ros__parameters:\n    joints: [waist_yaw]\n"
    _, ros = with_robot(text)
    problem = only_problem(ros)
    assert (problem.location.line, problem.path) == (line_of(text, "wave_controller:"),
                                                     "wave_controller")
    assert problem.message.startswith(
        "parameters for 'wave_controller', which the controller_manager does not load"
    )


def test_parameters_outside_ros__parameters_are_reported(with_robot, ros2_text):
    text = edit(ros2_text, "remote_policy_controller:\n  ros__parameters:\n",
                "remote_policy_controller:\n  parameters:\n")
    _, ros = with_robot(text)
    problem = only_problem(ros)
    section = text.splitlines().index("  parameters:")  # 1-based line of the line above
    assert (problem.location.line, problem.path) == (section, "remote_policy_controller")
    assert problem.message == (
        "remote_policy_controller must hold a ros__parameters: mapping of parameters"
    )


def test_ros_node_names_may_start_with_a_slash_and_use_wildcards(with_robot, ros2_text):
    text = "/**:\n  ros__parameters:\n    use_sim_time: false\n" + ros2_text.replace(
        "\ncontroller_manager:\n", "\n/controller_manager:\n"
    )
    robot, ros = with_robot(text)
    assert problems_in(ros) == []
    assert problems_in(robot) == []


def test_small_robot_can_name_a_small_ros_file(write):
    write("controller_manager:\n"
          "  ros__parameters:\n"
          "    update_rate: 250\n"
          "    zero_torque_controller:\n"
          "      type: bar/ZeroTorqueController\n"
          "zero_torque_controller:\n"
          "  ros__parameters:\n"
          "    joints: [hip, knee]\n", "ctrl.yaml")
    head = SMALL_ROBOT[: SMALL_ROBOT.index("controller_manager:")]
    loaded = load_config(write(head + "controller_manager:\n  ros2_parameters: ctrl.yaml\n"))
    assert loaded.config.controller_manager.update_rate == 250
    assert loaded.params["zero_torque_controller"].joints == ["hip", "knee"]


def test_standalone_ros_file_with_a_bad_rate_still_checks_fallbacks(with_robot, ros2_text):
    text = edit(ros2_text, "update_rate: 500", "update_rate: fast")
    text = edit(text, 'fallback_controllers: ["zero_torque_controller"]',
                'fallback_controllers: ["damping_controller"]')
    _, ros = with_robot(text)
    problems = problems_in(ros)
    assert [(p.location.line, p.path) for p in problems] == [
        (line_of(text, "update_rate"), f"{CM_ROS}.update_rate"),
        (line_after(text, "    damping_controller:", "fallback_controllers"),
         f"{CM_ROS}.damping_controller.fallback_controllers[0]"),
    ]
    assert problems[1].message == "damping_controller lists itself as a fallback controller"


# ---------------------------------------------------------------- current ROS 2 layouts
# Fixtures in tests/fixtures/ros2 copy the shapes of ros-controls/ros2_control_demos files
# (each names its source), with bar's controller types and a two-joint robot.
LAYOUTS = Path(__file__).resolve().parents[2] / "fixtures" / "ros2"


@pytest.fixture
def tiny(tmp_path):
    """``tiny(layout, text=None)`` → the two-joint robot file naming that ROS file."""

    def _tiny(layout: str, text: str | None = None) -> tuple[Path, Path]:
        robot = (LAYOUTS / "tiny_robot.yaml").read_text()
        robot_path = tmp_path / "tiny_robot.yaml"
        robot_path.write_text(robot.replace("per_controller.yaml", layout))
        ros_path = tmp_path / layout
        ros_path.write_text(text if text is not None else (LAYOUTS / layout).read_text())
        return robot_path, ros_path

    return _tiny


@pytest.mark.parametrize("layout", ["per_controller.yaml", "namespaced.yaml", "generic.yaml"])
def test_ros2_control_demos_layouts_load(tiny, layout):
    robot, ros = tiny(layout)
    assert problems_in(ros) == []
    loaded = load_config(robot)
    cm = loaded.config.controller_manager
    assert cm.update_rate == 100
    assert sorted(cm.controllers) == ["damping_controller", "joint_state_broadcaster",
                                      "zero_torque_controller"]
    assert cm.controllers["zero_torque_controller"].type == "bar/ZeroTorqueController"
    assert cm.controllers["damping_controller"].fallback_controllers == ["zero_torque_controller"]
    assert loaded.params["zero_torque_controller"].joints == ["joint1", "joint2"]
    assert list(loaded.params["damping_controller"].damping) == [1.0, 0.5]


def test_per_controller_update_rate_is_the_managers_not_a_parameter(tiny):
    robot, _ = tiny("per_controller.yaml")
    cm = load_config(robot).config.controller_manager
    assert cm.controllers["damping_controller"].update_rate == 50
    assert cm.controllers["zero_torque_controller"].update_rate in (None, 0, 0.0)


def test_a_bad_value_in_a_per_controller_section_points_into_the_ros_file(tiny):
    text = edit((LAYOUTS / "per_controller.yaml").read_text(), "damping: [1.0, 0.5]",
                "damping: [1.0, 0.5, 0.2]")
    robot, ros = tiny("per_controller.yaml", text)
    problem = only_problem(robot)
    assert (problem.location.file, problem.location.line) == (str(ros), line_of(text, "damping:"))
    assert problem.path == "damping_controller.ros__parameters.damping"


def test_a_rate_that_does_not_divide_the_managers_names_the_ros_key(tiny):
    text = edit((LAYOUTS / "per_controller.yaml").read_text(), "update_rate: 50",
                "update_rate: 30")
    robot, ros = tiny("per_controller.yaml", text)
    problem = only_problem(robot)
    assert (problem.location.file, problem.location.line) == (
        str(ros), line_of(text, "update_rate: 30"))
    assert "does not divide" in problem.message


def test_a_file_for_two_namespaces_says_bar_reads_one_robot_per_file(tiny):
    text = (LAYOUTS / "two_robots.yaml").read_text()
    robot, ros = tiny("two_robots.yaml")
    problem = only_problem(robot)
    assert (problem.location.file, problem.location.line) == (
        str(ros), line_of(text, "/rrbot_2/zero_torque_controller:"))
    assert "several namespaces (/rrbot_1, /rrbot_2" in problem.message
    assert "one robot per file" in problem.message
    assert "not a ROS 2 parameter file" not in problem.message


def test_parameters_for_every_node_other_than_use_sim_time_are_refused(tiny):
    text = edit((LAYOUTS / "namespaced.yaml").read_text(), "    use_sim_time: true\n",
                "    use_sim_time: true\n    joints: [joint1]\n")
    _, ros = tiny("namespaced.yaml", text)
    problem = only_problem(ros)
    assert (problem.location.line, problem.path) == (line_of(text, "joints: [joint1]"),
                                                     "/**.ros__parameters.joints")
    assert "bar applies no parameter to every node" in problem.message


def test_a_type_given_twice_differently_is_refused_where_the_second_is(tiny):
    text = edit((LAYOUTS / "per_controller.yaml").read_text(),
                "      type: bar/JointStateBroadcaster\n",
                "      type: bar/JointStateBroadcaster\n    zero_torque_controller:\n"
                "      type: bar/DampingController\n")
    _, ros = tiny("per_controller.yaml", text)
    problems = problems_in(ros)
    assert [(p.location.line, p.path) for p in problems][:1] == [
        (line_of(text, "type: bar/ZeroTorqueController"),
         "zero_torque_controller.ros__parameters.type")]
    assert "declares zero_torque_controller's type as 'bar/DampingController'" in \
        problems[0].message


def test_a_ros2_file_without_manager_or_types_is_never_called_not_a_ros2_file(tiny):
    text = "some_node:\n  ros__parameters:\n    rate: 10\n"
    _, ros = tiny("other.yaml", text)
    problems = problems_in(ros)
    assert problems, "a ROS 2 file bar cannot use must be reported"
    assert problems[0].path == "some_node"
    assert "which the controller_manager does not load" in problems[0].message
    assert all("not a ROS 2 parameter file" not in p.message for p in problems)
