"""One run reports every problem, each as ``FILE:LINE:COLUMN: key.path: message``."""

from __future__ import annotations

import re

import pytest

from bar.config import load_config
from bar.errors import ConfigError

from .helpers import SMALL_ROBOT, edit, line_of, problems_in

POSE_1 = "pose_segment_1: [0, 0, 0, 0, 0, 0,  0, 0, 0, 0, 0, 0,  0,  "

# (old, new) edits of configs/bar_lite.yaml, each of which breaks one thing.
BREAKAGES = {
    "unknown-top-level-key": ("\nhardware:", "\nhardwre:"),
    "missing-required-key": ("  name: bar_lite\n", ""),
    "wrong-type": ("  update_rate: 500", "  update_rate: fast"),
    "nan": ("stiffness_limit: 300.0", "stiffness_limit: .nan"),
    "limits-reversed": ("position_limits: [-0.26, 0.26], velocity_limit: 37, effort_limit: 50}\n"
                        "    - {name: right_hip_pitch",
                        "position_limits: [0.26, -0.26], velocity_limit: 37, effort_limit: 50}\n"
                        "    - {name: right_hip_pitch"),
    "unknown-type": ("type: bar/StandbyController", "type: bar/StandbyControler"),
    "short-pose": ("pose_segment_1: [0, 0, 0,", "pose_segment_1: [0, 0,"),
    "unknown-param": ("stale_command_timeout_ms: 100", "stale_timeout_ms: 100"),
    "pose-outside-limits": (f"{POSE_1}-0.6, 0.25, 0, 1.2", f"{POSE_1}-0.6, 0.25, 0, 3.2"),
    "stiffness-too-high": ("target_stiffness: [100,", "target_stiffness: [400,"),
    "undefined-fallback": ("fallback_controllers: [zero_torque_controller]",
                           "fallback_controllers: [zero_torqe_controller]"),
    "self-fallback": ("fallback_controllers: [zero_torque_controller]",
                      "fallback_controllers: [damping_controller]"),
}


@pytest.mark.parametrize("old,new", BREAKAGES.values(), ids=BREAKAGES.keys())
def test_every_problem_reads_file_line_column_path_message(write, bar_lite_text, old, new):
    path = write(edit(bar_lite_text, old, new))
    problems = problems_in(path)
    assert problems
    pattern = re.compile(rf"^{re.escape(str(path))}:\d+:\d+: [\w.\[\]]+: \S")
    for problem in problems:
        assert problem.location.line >= 1 and problem.location.column >= 1
        assert pattern.match(str(problem)), str(problem)
        assert problem.as_dict() == {
            "file": str(path),
            "line": problem.location.line,
            "column": problem.location.column,
            "path": problem.path,
            "message": problem.message,
        }


def test_three_independent_errors_give_three_problems_in_one_run(write, bar_lite_text):
    text = bar_lite_text
    for name in ("wrong-type", "short-pose", "undefined-fallback"):
        text = edit(text, *BREAKAGES[name])
    problems = problems_in(write(text))
    assert sorted((p.location.line, p.path) for p in problems) == sorted([
        (line_of(text, "update_rate: fast"), "controller_manager.update_rate"),
        (line_of(text, "pose_segment_1:"),
         "controller_manager.controllers.standby_controller.params.pose_segment_1"),
        (line_of(text, "zero_torqe_controller"),
         "controller_manager.controllers.damping_controller.fallback_controllers[0]"),
    ])


def test_problems_come_in_reading_order(write, bar_lite_text):
    names = ("unknown-top-level-key", "missing-required-key", "wrong-type",
             "unknown-param", "pose-outside-limits", "stiffness-too-high", "undefined-fallback")
    text = bar_lite_text
    for name in names:
        text = edit(text, *BREAKAGES[name])
    problems = problems_in(write(text))
    assert len(problems) == len(names)
    where = [(p.location.line, p.location.column) for p in problems]
    assert where == sorted(where)


def test_schema_errors_and_controller_errors_are_reported_together(write, bar_lite_text):
    """A robot-section error does not hide the errors of the controllers."""
    text = bar_lite_text
    for name in ("nan", "missing-required-key", "unknown-param", "pose-outside-limits",
                 "undefined-fallback"):
        text = edit(text, *BREAKAGES[name])
    paths = [p.path for p in problems_in(write(text))]
    assert paths == [
        "robot.name",
        "robot.stiffness_limit",
        "controller_manager.controllers.damping_controller.fallback_controllers[0]",
        "controller_manager.controllers.standby_controller.params.pose_segment_1[16]",
        "controller_manager.controllers.remote_policy_controller.params.stale_timeout_ms",
    ]


def test_many_errors_in_one_controller_are_all_reported(write):
    text = SMALL_ROBOT + (
        "    standby_controller:\n"
        "      type: bar/StandbyController\n"
        "      fallback_controllers: [standby_controller, nowhere]\n"
        "      params:\n"
        "        joints: [hip, knee]\n"
        "        target_stiffness: [10.0, 90.0]\n"
        "        target_damping: [1.0]\n"
        "        segment_durations: [1.0]\n"
        "        pose_segment_0: [0.0, 5.0]\n"
    )
    problems = problems_in(write(text))
    assert sorted((p.location.line, p.path.rsplit(".", 1)[-1]) for p in problems) == [
        (15, "fallback_controllers[0]"),
        (15, "fallback_controllers[1]"),
        (18, "target_stiffness[1]"),
        (19, "target_damping"),
        (21, "pose_segment_0[1]"),
    ]


def test_load_config_raises_one_config_error_listing_every_problem(write, bar_lite_text):
    text = bar_lite_text
    for name in ("wrong-type", "short-pose", "undefined-fallback"):
        text = edit(text, *BREAKAGES[name])
    path = write(text)
    with pytest.raises(ConfigError) as caught:
        load_config(path)
    assert len(caught.value.problems) == 3
    lines = str(caught.value).splitlines()
    assert len(lines) == 3 and all(line.startswith(f"{path}:") for line in lines)


def test_fallbacks_are_checked_even_when_the_manager_section_is_malformed(write):
    text = SMALL_ROBOT.replace("controller_manager:\n", "controller_manager:\n  update_rate: -5\n")
    text += "    damping_controller:\n      type: bar/DampingController\n"
    text += "      fallback_controllers: [nowhere]\n      params: {joints: [hip, knee]}\n"
    problems = problems_in(write(text))
    assert [(p.location.line, p.path.rsplit(".", 1)[-1]) for p in problems] == [
        (8, "update_rate"),
        (16, "fallback_controllers[0]"),
    ]


def test_broken_robot_name_does_not_stop_joint_checks(write):
    text = SMALL_ROBOT.replace("  name: tiny\n", "  name: ''\n").replace(
        "joints: [hip, knee]", "joints: [hip, kne]"
    )
    problems = problems_in(write(text))
    assert [(p.location.line, p.message) for p in problems] == [
        (2, "must not be empty"),
        (12, "joint 'kne' is not a joint of robot (unnamed); did you mean 'knee'?"),
    ]


def test_broken_gain_limit_is_not_replaced_by_a_guess(write):
    text = SMALL_ROBOT.replace("stiffness_limit: 50.0", "stiffness_limit: -1") + (
        "    rl_policy_controller:\n"
        "      type: bar/RLPolicyController\n"
        "      params:\n"
        "        joints: [hip, knee]\n"
        "        default_joint_position: [0.0, 0.5]\n"
        "        action_scale: [0.25, 0.25]\n"
        "        stiffness: [1000.0, 1000.0]\n"
        "        damping: [1.0, 1.0]\n"
    )
    problems = problems_in(write(text))
    assert [p.path for p in problems] == ["robot.stiffness_limit"]
