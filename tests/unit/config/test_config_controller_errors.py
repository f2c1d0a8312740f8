"""Controller sections checked against their type, the robot's joints and limits, each other."""

from __future__ import annotations

from .helpers import (
    JOINTS,
    SMALL_ROBOT,
    column_of,
    edit,
    line_after,
    line_of,
    only_problem,
    problems_in,
)

CONTROLLERS = "controller_manager.controllers"
STANDBY = f"{CONTROLLERS}.standby_controller.params"
POSE_1 = "pose_segment_1: [0, 0, 0, 0, 0, 0,  0, 0, 0, 0, 0, 0,  0,  -0.6, 0.25, 0, 1.2, 0.2"
DAMPING = "damping: [3, 3, 3, 3, 1.5, 1.5,"


def test_unknown_controller_type_names_the_closest_known_type(write, bar_lite_text):
    text = edit(bar_lite_text, "type: bar/StandbyController", "type: bar/StandbyControler")
    problem = only_problem(write(text))
    assert problem.location.line == line_of(text, "bar/StandbyControler")
    assert problem.location.column == column_of(text, "type: bar/StandbyControler")
    assert problem.path == f"{CONTROLLERS}.standby_controller.type"
    assert problem.message.startswith(
        "unknown controller type 'bar/StandbyControler'; did you mean 'bar/StandbyController'?"
    )
    assert "bar/ZeroTorqueController" in problem.message, "the known types are listed"


def test_pose_segment_with_one_value_too_few_says_how_many_of_each(write, bar_lite_text):
    text = edit(bar_lite_text, "pose_segment_1: [0, 0, 0,", "pose_segment_1: [0, 0,")
    problem = only_problem(write(text))
    assert problem.location.line == line_of(text, "pose_segment_1:")
    assert problem.location.column == column_of(text, "pose_segment_1:")
    assert problem.path == f"{STANDBY}.pose_segment_1"
    assert problem.message == "pose_segment_1 has 22 values; joints has 23"


def test_missing_pose_segment_points_at_the_controller_params(write, bar_lite_text):
    pose_line = bar_lite_text.splitlines()[line_of(bar_lite_text, "pose_segment_1:") - 1]
    text = edit(bar_lite_text, pose_line + "\n", "")
    problem = only_problem(write(text))
    assert problem.location.line == line_after(text, "standby_controller:", "params:")
    assert problem.path == f"{STANDBY}.pose_segment_1"
    assert problem.message == "pose_segment_1 is missing: segment_durations has 2 segments"


def test_extra_pose_segment_has_no_segment_to_belong_to(write, bar_lite_text):
    zeros = ", ".join(["0"] * 23)
    text = edit(bar_lite_text, "        segment_durations: [2.0, 2.0]\n",
                f"        segment_durations: [2.0, 2.0]\n        pose_segment_2: [{zeros}]\n")
    problem = only_problem(write(text))
    assert problem.location.line == line_of(text, "pose_segment_2:")
    assert problem.path == f"{STANDBY}.pose_segment_2"
    assert problem.message == (
        "pose_segment_2 has no segment: segment_durations has 2 (indices 0..1)"
    )


def test_unknown_param_key_suggests_the_closest_parameter(write, bar_lite_text):
    text = edit(bar_lite_text, "stale_command_timeout_ms: 100", "stale_timeout_ms: 100")
    problem = only_problem(write(text))
    assert problem.location.line == line_of(text, "stale_timeout_ms")
    assert problem.location.column == column_of(text, "stale_timeout_ms")
    assert problem.path == f"{CONTROLLERS}.remote_policy_controller.params.stale_timeout_ms"
    assert problem.message == (
        "unknown key 'stale_timeout_ms'; did you mean 'stale_command_timeout_ms'?"
    )


def test_misspelt_pose_segment_suggests_the_pose_segment_family(write, bar_lite_text):
    text = edit(bar_lite_text, "pose_segment_1:", "pose_segment_1x:")
    problems = problems_in(write(text))
    unknown = [p for p in problems if p.path == f"{STANDBY}.pose_segment_1x"]
    assert [p.message for p in unknown] == [
        "unknown key 'pose_segment_1x'; did you mean 'pose_segment_<i>'?"
    ]
    assert unknown[0].location.line == line_of(text, "pose_segment_1x")


def test_controller_joint_not_in_the_robot_suggests_the_closest_joint(write):
    text = SMALL_ROBOT.replace("joints: [hip, knee]", "joints: [hip, kne]")
    problem = only_problem(write(text))
    assert (problem.location.line, problem.location.column) == (12, column_of(text, "kne]"))
    assert problem.path == f"{CONTROLLERS}.zero_torque_controller.params.joints[1]"
    assert problem.message == "joint 'kne' is not a joint of robot tiny; did you mean 'knee'?"


def test_typo_in_a_shared_joint_list_is_reported_once_per_controller_at_the_anchor(
    write, bar_lite_text
):
    text = edit(bar_lite_text, "joints: &joints [\n          left_hip_pitch,",
                "joints: &joints [\n          left_hip_pich,")
    problems = problems_in(write(text))
    users = ["zero_torque_controller", "damping_controller", "standby_controller",
             "rl_policy_controller", "remote_policy_controller"]
    assert [p.path for p in problems] == [f"{CONTROLLERS}.{c}.params.joints[0]" for c in users]
    assert {p.location.line for p in problems} == {line_of(text, "left_hip_pich")}
    assert {p.message for p in problems} == {
        "joint 'left_hip_pich' is not a joint of robot bar_lite; did you mean 'left_hip_pitch'?"
    }


def test_broadcaster_joint_not_in_the_robot_is_one_problem(write):
    text = SMALL_ROBOT + (
        "    joint_state_broadcaster:\n"
        "      type: bar/JointStateBroadcaster\n"
        "      params: {joints: [ankle]}\n"
    )
    problem = only_problem(write(text))
    assert (problem.location.line, problem.path) == (
        15, f"{CONTROLLERS}.joint_state_broadcaster.params.joints[0]"
    )
    assert problem.message == "joint 'ankle' is not a joint of robot tiny"


def test_pose_outside_the_joint_limits_names_the_joint_and_its_limits(write, bar_lite_text):
    text = edit(bar_lite_text, POSE_1, POSE_1.replace("1.2, 0.2", "3.2, 0.2"))
    problem = only_problem(write(text))
    assert problem.location.line == line_of(text, "pose_segment_1:")
    assert problem.location.column == column_of(text, "3.2")
    assert problem.path == f"{STANDBY}.pose_segment_1[16]"
    assert JOINTS[16] == "left_elbow"
    assert problem.message == (
        "pose_segment_1[16] = 3.2 rad for left_elbow is outside its position limits [-0.2, 2.4]"
    )


def test_default_joint_position_outside_the_limits_is_refused(write):
    text = SMALL_ROBOT + (
        "    rl_policy_controller:\n"
        "      type: bar/RLPolicyController\n"
        "      params:\n"
        "        joints: [hip, knee]\n"
        "        default_joint_position: [0.0, -0.5]\n"
        "        action_scale: [0.25, 0.25]\n"
        "        stiffness: [10.0, 10.0]\n"
        "        damping: [1.0, 1.0]\n"
    )
    problem = only_problem(write(text))
    assert (problem.location.line, problem.location.column) == (17, column_of(text, "-0.5"))
    assert problem.path == f"{CONTROLLERS}.rl_policy_controller.params.default_joint_position[1]"
    assert problem.message == (
        "default_joint_position[1] = -0.5 rad for knee is outside its position limits [0.0, 2.0]"
    )


def test_stiffness_above_the_robot_limit_is_refused(write, bar_lite_text):
    text = edit(bar_lite_text, "target_stiffness: [100,", "target_stiffness: [400,")
    problem = only_problem(write(text))
    assert problem.location.line == line_of(text, "target_stiffness:")
    assert problem.location.column == column_of(text, "400")
    assert problem.path == f"{STANDBY}.target_stiffness[0]"
    assert problem.message == (
        "target_stiffness[0] = 400.0 for left_hip_pitch exceeds its stiffness limit 300.0"
    )


def test_joint_stiffness_limit_overrides_the_robot_limit(write):
    text = SMALL_ROBOT.replace("effort_limit: 20}\n    - {name: knee",
                               "effort_limit: 20, stiffness_limit: 5}\n    - {name: knee") + (
        "    rl_policy_controller:\n"
        "      type: bar/RLPolicyController\n"
        "      params:\n"
        "        joints: [hip, knee]\n"
        "        default_joint_position: [0.0, 0.5]\n"
        "        action_scale: [0.25, 0.25]\n"
        "        stiffness: [10.0, 10.0]\n"
        "        damping: [1.0, 1.0]\n"
    )
    problem = only_problem(write(text))
    assert (problem.location.line, problem.path) == (
        19, f"{CONTROLLERS}.rl_policy_controller.params.stiffness[0]"
    )
    assert problem.message == "stiffness[0] = 10.0 for hip exceeds its stiffness limit 5.0"


def test_damping_above_the_robot_limit_is_refused(write, bar_lite_text):
    text = edit(bar_lite_text, DAMPING, DAMPING.replace("[3,", "[30,"))
    problem = only_problem(write(text))
    assert (problem.location.line, problem.location.column) == (
        line_of(text, "damping: [30,"), column_of(text, "damping: [30,") + len("damping: [")
    )
    assert problem.path == f"{CONTROLLERS}.damping_controller.params.damping[0]"
    assert problem.message == "damping[0] = 30.0 for left_hip_pitch exceeds its damping limit 20.0"


def test_damping_vector_of_the_wrong_length_is_refused(write, bar_lite_text):
    text = edit(bar_lite_text, DAMPING, DAMPING.replace("[3, 3,", "[3,"))
    problem = only_problem(write(text))
    assert problem.location.line == line_of(text, "damping: [3, 3, 3, 1.5")
    assert problem.message == "damping has 22 values; joints has 23"


def test_empty_damping_vector_falls_back_to_the_scalar(write, bar_lite_text):
    line = bar_lite_text.splitlines()[line_of(bar_lite_text, DAMPING) - 1]
    assert problems_in(write(edit(bar_lite_text, line, "        damping: []"))) == []


def test_fallback_to_an_undefined_controller_suggests_the_closest(write, bar_lite_text):
    text = edit(bar_lite_text, "fallback_controllers: [zero_torque_controller]",
                "fallback_controllers: [zero_torqe_controller]")
    problem = only_problem(write(text))
    assert problem.location.line == line_of(text, "zero_torqe_controller")
    assert problem.location.column == column_of(text, "zero_torqe_controller")
    assert problem.path == f"{CONTROLLERS}.damping_controller.fallback_controllers[0]"
    assert problem.message == (
        "fallback controller 'zero_torqe_controller' is not defined; "
        "did you mean 'zero_torque_controller'?"
    )


def test_fallback_given_in_part_suggests_the_full_name(write, bar_lite_text):
    text = edit(bar_lite_text, "fallback_controllers: [zero_torque_controller]",
                "fallback_controllers: [zero_torque]")
    assert only_problem(write(text)).message == (
        "fallback controller 'zero_torque' is not defined; did you mean 'zero_torque_controller'?"
    )


def test_fallback_to_itself_is_refused(write, bar_lite_text):
    text = edit(bar_lite_text, "fallback_controllers: [zero_torque_controller]",
                "fallback_controllers: [damping_controller]")
    problem = only_problem(write(text))
    assert problem.location.line == line_after(text, "  damping_controller:", "fallback_")
    assert problem.path == f"{CONTROLLERS}.damping_controller.fallback_controllers[0]"
    assert problem.message == "damping_controller lists itself as a fallback controller"


def test_robot_without_zero_torque_controller_is_refused(write):
    text = SMALL_ROBOT.replace("zero_torque_controller:", "limp_controller:")
    problem = only_problem(write(text))
    assert (problem.location.line, problem.path) == (8, CONTROLLERS)
    assert problem.message.startswith("no zero_torque_controller is defined")


def test_unknown_startup_controller_is_refused(write):
    text = SMALL_ROBOT.replace(
        "controller_manager:\n", "controller_manager:\n  startup_controllers: [zero_torque]\n"
    )
    problem = only_problem(write(text))
    assert (problem.location.line, problem.path) == (8, "controller_manager.startup_controllers[0]")
    assert "did you mean 'zero_torque_controller'?" in problem.message


def test_controller_without_type_is_refused(write):
    problem = only_problem(write(SMALL_ROBOT.replace("      type: bar/ZeroTorqueController\n", "")))
    assert (problem.location.line, problem.path) == (
        9, f"{CONTROLLERS}.zero_torque_controller.type"
    )
    assert problem.message == "required, but missing"


def test_params_given_as_a_list_expect_a_mapping_and_nothing_else(write):
    text = SMALL_ROBOT.replace("      params:\n        joints: [hip, knee]\n",
                               "      params: [hip, knee]\n")
    problem = only_problem(write(text))
    assert (problem.location.line, problem.path) == (
        11, f"{CONTROLLERS}.zero_torque_controller.params"
    )
    assert problem.message == "expected a mapping (key: value), got a list of 2 items"


def test_empty_params_report_only_that_they_are_empty(write):
    problem = only_problem(write(SMALL_ROBOT.replace("        joints: [hip, knee]\n", "")))
    assert (problem.location.line, problem.path) == (
        11, f"{CONTROLLERS}.zero_torque_controller.params"
    )
    assert problem.message == "expected a mapping (key: value), got nothing (an empty value)"


def test_joint_listed_twice_in_a_controller_is_refused(write):
    problem = only_problem(write(SMALL_ROBOT.replace("joints: [hip, knee]", "joints: [hip, hip]")))
    assert (problem.location.line, problem.path) == (
        12, f"{CONTROLLERS}.zero_torque_controller.params.joints"
    )
    assert problem.message == "joint 'hip' is listed twice"


def test_joint_names_must_be_text(write):
    problem = only_problem(write(SMALL_ROBOT.replace("joints: [hip, knee]", "joints: [hip, 2]")))
    assert (problem.location.line, problem.path) == (
        12, f"{CONTROLLERS}.zero_torque_controller.params.joints[1]"
    )
    assert problem.message == "expected text, got 2"


def test_remote_policy_stale_policy_must_be_passive_or_hold(write, bar_lite_text):
    text = edit(bar_lite_text, "stale_command_policy: passive", "stale_command_policy: freeze")
    problem = only_problem(write(text))
    assert problem.location.line == line_of(text, "stale_command_policy")
    assert problem.message == "must be 'passive' or 'hold', got 'freeze'"


def test_negative_segment_duration_is_refused(write, bar_lite_text):
    text = edit(bar_lite_text, "segment_durations: [2.0, 2.0]", "segment_durations: [2.0, -1.0]")
    problem = only_problem(write(text))
    assert problem.location.line == line_of(text, "segment_durations")
    assert problem.path == f"{STANDBY}.segment_durations"
    assert "segment_durations[1] is -1.0" in problem.message
