"""Shape errors — unknown, missing, mistyped and out-of-range keys — located and explained."""

from __future__ import annotations

import pytest

from .helpers import SMALL_ROBOT, column_of, edit, line_of, only_problem, problems_in

STANDBY = "controller_manager.controllers.standby_controller.params"


def test_unknown_top_level_key_suggests_the_closest_known_key(write, bar_lite_text):
    text = edit(bar_lite_text, "\nhardware:", "\nhardwre:")
    problem = only_problem(write(text))
    assert (problem.location.line, problem.location.column) == (line_of(text, "hardwre:"), 1)
    assert problem.path == "hardwre"
    assert problem.message == "unknown key 'hardwre'; did you mean 'hardware'?"


def test_unknown_key_with_no_close_match_lists_the_known_keys(write):
    problem = only_problem(write(SMALL_ROBOT + "xyzzy: 1\n"))
    assert problem.location.line == 13
    assert problem.message.startswith("unknown key 'xyzzy'; known: ['robot', 'hardware', ")


def test_unknown_key_inside_a_joint_suggests_the_closest(write):
    text = SMALL_ROBOT.replace("effort_limit: 20}", "effort_limit: 20, stifness_limit: 5}", 1)
    problem = only_problem(write(text))
    assert (problem.location.line, problem.location.column) == (5, column_of(text, "stifness"))
    assert problem.path == "robot.joints[0].stifness_limit"
    assert problem.message == "unknown key 'stifness_limit'; did you mean 'stiffness_limit'?"


def test_missing_required_key_points_at_the_mapping_that_lacks_it(write, bar_lite_text):
    text = edit(bar_lite_text, "  name: bar_lite\n", "")
    problem = only_problem(write(text))
    assert (problem.location.line, problem.location.column) == (line_of(text, "robot:"), 1)
    assert problem.path == "robot.name"
    assert problem.message == "required, but missing"


def test_missing_joint_limit_names_the_joint_entry(write):
    problem = only_problem(write(SMALL_ROBOT.replace(" velocity_limit: 10,", "", 1)))
    assert (problem.location.line, problem.path) == (5, "robot.joints[0].velocity_limit")
    assert problem.message == "required, but missing"


def test_missing_controller_manager_section_is_reported(write):
    text = SMALL_ROBOT[: SMALL_ROBOT.index("controller_manager:")]
    problem = only_problem(write(text))
    assert (problem.location.line, problem.path) == (1, "controller_manager")
    assert problem.message == "required, but missing"


def test_wrong_type_says_what_was_expected_and_what_was_found(write, bar_lite_text):
    text = edit(bar_lite_text, "  update_rate: 500", "  update_rate: fast")
    problem = only_problem(write(text))
    assert (problem.location.line, problem.location.column) == (line_of(text, "update_rate"), 3)
    assert problem.path == "controller_manager.update_rate"
    assert problem.message == "expected a number, got 'fast'"


def test_section_given_as_a_scalar_expects_a_mapping(write):
    problem = only_problem(write(SMALL_ROBOT + "hardware: mock\n"))
    assert (problem.location.line, problem.path) == (13, "hardware")
    assert problem.message == "expected a mapping (key: value), got 'mock'"


def test_empty_section_says_it_got_nothing(write):
    text = "robot:\n" + SMALL_ROBOT[SMALL_ROBOT.index("controller_manager") :]
    problem = only_problem(write(text))
    assert (problem.location.line, problem.path) == (1, "robot")
    assert problem.message == "expected a mapping (key: value), got nothing (an empty value)"


@pytest.mark.parametrize("nan", [".nan", ".NaN", ".NAN"])
def test_nan_is_refused(write, bar_lite_text, nan):
    text = edit(bar_lite_text, "stiffness_limit: 300.0", f"stiffness_limit: {nan}")
    problem = only_problem(write(text))
    assert problem.location.line == line_of(text, "stiffness_limit:")
    assert problem.path == "robot.stiffness_limit"
    assert problem.message == "must be a finite number, got .nan"


def test_nan_in_a_pose_is_refused_at_its_item(write, bar_lite_text):
    text = edit(bar_lite_text, "pose_segment_1: [0, 0,", "pose_segment_1: [0, .nan,")
    problem = only_problem(write(text))
    assert problem.location.line == line_of(text, "pose_segment_1:")
    assert problem.location.column == column_of(text, ".nan")
    assert problem.path == f"{STANDBY}.pose_segment_1[1]"
    assert problem.message == "must be a finite number, got .nan"


def test_infinity_is_refused(write):
    text = SMALL_ROBOT.replace("effort_limit: 20}", "effort_limit: .inf}", 1)
    problem = only_problem(write(text))
    assert (problem.location.line, problem.path) == (5, "robot.joints[0].effort_limit")
    assert problem.message == "must be a finite number, got .inf"


def test_non_positive_limit_is_refused_with_its_bound(write):
    problem = only_problem(write(SMALL_ROBOT.replace("velocity_limit: 10", "velocity_limit: 0", 1)))
    assert (problem.location.line, problem.path) == (5, "robot.joints[0].velocity_limit")
    assert problem.message == "must be greater than 0, got 0"


def test_position_limits_lower_above_upper_is_refused_at_the_limits(write, bar_lite_text):
    text = edit(bar_lite_text, "left_knee,            position_limits: [-0.09, 2.8]",
                "left_knee,            position_limits: [2.8, -0.09]")
    problem = only_problem(write(text))
    assert problem.location.line == line_of(text, "[2.8, -0.09]")
    assert problem.location.column == column_of(text, "position_limits: [2.8, -0.09]")
    assert problem.path == "robot.joints[3].position_limits"
    assert problem.message == (
        "lower limit 2.8 must be below upper limit -0.09 (write [lower, upper])"
    )


def test_position_limits_equal_is_refused(write):
    problem = only_problem(write(SMALL_ROBOT.replace("[0.0, 2.0]", "[1.0, 1.0]")))
    assert (problem.location.line, problem.path) == (6, "robot.joints[1].position_limits")
    assert "lower limit 1.0 must be below upper limit 1.0" in problem.message


def test_position_limits_with_three_values_is_refused(write):
    problem = only_problem(write(SMALL_ROBOT.replace("[0.0, 2.0]", "[0.0, 1.0, 2.0]")))
    assert (problem.location.line, problem.path) == (6, "robot.joints[1].position_limits")
    assert problem.message == "takes at most 2 items, got 3"


def test_duplicate_joint_name_points_at_the_second_one(write, bar_lite_text):
    text = edit(
        bar_lite_text,
        "    - {name: waist_yaw, ",
        "    - {name: left_knee, position_limits: [-0.09, 2.8], velocity_limit: 20, "
        "effort_limit: 139}\n    - {name: waist_yaw, ",
    )
    problem = only_problem(write(text))
    again = "name: left_knee, position_limits"
    assert (problem.location.line, problem.location.column) == (
        line_of(text, again),
        column_of(text, again),
    )
    assert problem.path == "robot.joints[12].name"
    first = line_of(text, "left_knee,            position")
    assert problem.message == (
        f"joint 'left_knee' is listed twice (first as robot.joints[3], line {first})"
    )


def test_unknown_hardware_type_points_at_the_type(write):
    problem = only_problem(write(SMALL_ROBOT + "hardware:\n  type: warp_drive\n"))
    assert (problem.location.line, problem.location.column) == (14, 3)
    assert problem.path == "hardware.type"
    assert problem.message.startswith("unknown type 'warp_drive'; known: ")
    assert "'mock'" in problem.message


def test_empty_joint_list_is_refused(write):
    joints = SMALL_ROBOT[SMALL_ROBOT.index("  joints:") : SMALL_ROBOT.index("controller_")]
    problems = problems_in(write(SMALL_ROBOT.replace(joints, "  joints: []\n")))
    first = problems[0]
    assert (first.location.line, first.path, first.message) == (
        4, "robot.joints", "needs at least 1 item, got 0"
    )
