"""``bar validate`` as a user runs it: the installed console script, in a subprocess.

The console script itself runs for one exit status of each kind (0, 1 and 2); every other
check runs the same ``main`` in this process (``in_process.bar_main``: no interpreter
start-up and no re-import of bar per check).

Exit 0 when every file is valid, 1 when any problem was found (every one printed), 2 for
usage errors or unreadable files; ``--format json`` prints a list of
{file, line, column, path, message}. No input ever makes it print a traceback.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from in_process import bar_main

REPO = Path(__file__).resolve().parents[2]
BAR_LITE = REPO / "configs" / "bar_lite.yaml"
ROS2_FILE = REPO / "configs" / "bar_lite_controllers.yaml"
ROS2_ROBOT = REPO / "tests" / "fixtures" / "configs" / "bar_lite_ros2.yaml"
SCRIPT = Path(sys.executable).with_name("bar")
COMMAND = [str(SCRIPT)] if SCRIPT.exists() else [sys.executable, "-m", "bar.cli.main"]
PROBLEM_LINE = re.compile(r"^(?P<file>.+?):(?P<line>\d+):(?P<column>\d+): (?P<rest>.+)$")
FIELDS = {"file", "line", "column", "path", "message"}


def bar_validate(*args: str | Path, cwd: Path = REPO,
                 console_script: bool = False) -> subprocess.CompletedProcess[str]:
    """``bar validate ARGS``, finished (never a traceback): in this process, or as the
    installed console script in a subprocess when ``console_script``."""
    if not console_script:
        done = bar_main("validate", *args, cwd=cwd)
    else:
        done = subprocess.run(
            [*COMMAND, "validate", *map(str, args)],
            cwd=cwd,
            capture_output=True,
            text=True,
            timeout=120,
        )
    for stream in (done.stdout, done.stderr):
        assert "Traceback" not in stream, stream
        assert "internal error" not in stream, stream
    return done


def three_errors(tmp_path: Path) -> Path:
    """bar_lite with a wrong type, a short pose and an undefined fallback."""
    text = BAR_LITE.read_text(encoding="utf-8")
    for old, new in (
        ("  update_rate: 500", "  update_rate: fast"),
        ("pose_segment_1: [0, 0, 0,", "pose_segment_1: [0, 0,"),
        ("fallback_controllers: [zero_torque_controller]",
         "fallback_controllers: [zero_torqe_controller]"),
    ):
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    path = tmp_path / "broken.yaml"
    path.write_text(text, encoding="utf-8")
    return path


def test_console_script_is_installed():
    assert SCRIPT.exists(), f"no bar console script next to {sys.executable}"


def test_without_arguments_it_checks_the_shipped_config_and_exits_0():
    done = bar_validate(console_script=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.splitlines() == ["configs/bar_lite.yaml: OK"]


def test_shipped_robot_file_ros_file_and_ros_robot_file_all_pass_at_once():
    done = bar_validate(BAR_LITE, ROS2_FILE, ROS2_ROBOT)
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.splitlines() == [f"{BAR_LITE}: OK", f"{ROS2_FILE}: OK", f"{ROS2_ROBOT}: OK"]


def test_broken_file_exits_1_and_prints_every_problem_with_its_location(tmp_path):
    broken = three_errors(tmp_path)
    done = bar_validate(broken)
    assert done.returncode == 1
    lines = done.stdout.splitlines()
    assert lines[-1] == f"{broken}: 3 problems"
    problems = [PROBLEM_LINE.match(line) for line in lines[:-1]]
    assert all(problems) and len(problems) == 3, done.stdout
    text = broken.read_text().splitlines()
    # in reading order: the fallback (damping_controller) comes before standby's pose
    for match, marker in zip(problems, ("update_rate: fast", "zero_torqe_controller",
                                        "pose_segment_1:"), strict=True):
        assert match["file"] == str(broken)
        assert marker in text[int(match["line"]) - 1]
    assert problems[0]["rest"] == "controller_manager.update_rate: expected a number, got 'fast'"
    assert problems[2]["rest"].endswith(
        "params.pose_segment_1: pose_segment_1 has 22 values; joints has 23"
    )


def test_valid_and_broken_files_together_report_each_and_exit_1(tmp_path):
    broken = three_errors(tmp_path)
    done = bar_validate(BAR_LITE, broken, console_script=True)
    assert done.returncode == 1
    assert f"{BAR_LITE}: OK" in done.stdout.splitlines()
    assert f"{broken}: 3 problems" in done.stdout.splitlines()


def test_missing_file_exits_2_and_says_so(tmp_path):
    done = bar_validate(tmp_path / "nope.yaml")
    assert done.returncode == 2
    missing = tmp_path / "nope.yaml"
    assert done.stderr.strip() == f"bar validate: cannot read {missing}: no such file"


def test_missing_file_among_good_ones_still_checks_the_others_and_exits_2(tmp_path):
    done = bar_validate(BAR_LITE, tmp_path / "nope.yaml", console_script=True)
    assert done.returncode == 2
    assert done.stdout.splitlines() == [f"{BAR_LITE}: OK"]
    assert "cannot read" in done.stderr


def test_directory_exits_2_and_says_it_is_a_directory(tmp_path):
    done = bar_validate(tmp_path)
    assert done.returncode == 2
    assert done.stderr.strip() == (
        f"bar validate: cannot read {tmp_path}: is a directory, not a file"
    )


def test_unknown_option_is_a_usage_error():
    done = bar_validate("--format", "xml")
    assert done.returncode == 2
    assert "usage: bar validate" in done.stderr


def test_json_output_parses_and_has_every_field(tmp_path):
    broken = three_errors(tmp_path)
    done = bar_validate("--format", "json", broken)
    assert done.returncode == 1
    problems = json.loads(done.stdout)
    assert len(problems) == 3
    for p in problems:
        assert set(p) == FIELDS
        assert p["file"] == str(broken)
        assert isinstance(p["line"], int) and isinstance(p["column"], int)
        assert p["line"] >= 1 and p["column"] >= 1
    assert [p["path"] for p in problems] == [
        "controller_manager.update_rate",
        "controller_manager.controllers.damping_controller.fallback_controllers[0]",
        "controller_manager.controllers.standby_controller.params.pose_segment_1",
    ]
    assert problems[2]["message"] == "pose_segment_1 has 22 values; joints has 23"


def test_json_output_for_valid_files_is_an_empty_list():
    done = bar_validate("--format", "json", BAR_LITE, ROS2_FILE)
    assert done.returncode == 0
    assert json.loads(done.stdout) == []


def test_json_output_gathers_the_problems_of_several_files(tmp_path):
    broken = three_errors(tmp_path)
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    done = bar_validate("--format", "json", broken, BAR_LITE, empty)
    assert done.returncode == 1
    problems = json.loads(done.stdout)
    assert [p["file"] for p in problems] == [str(broken)] * 3 + [str(empty)]


def test_json_output_stays_parseable_when_a_file_is_missing(tmp_path):
    done = bar_validate("--format", "json", tmp_path / "nope.yaml")
    assert done.returncode == 2
    assert json.loads(done.stdout) == []


def test_problems_in_a_ros_file_are_printed_with_the_ros_file_and_its_lines(tmp_path):
    text = ROS2_FILE.read_text(encoding="utf-8")
    old = "target_stiffness: [100.0,"
    assert text.count(old) == 1
    ros = tmp_path / "ctrl.yaml"
    ros.write_text(text.replace(old, "target_stiffness: [400.0,"))
    head = BAR_LITE.read_text(encoding="utf-8")
    head = head[: head.index("\ncontroller_manager:")]
    robot = tmp_path / "robot.yaml"
    robot.write_text(head + "\ncontroller_manager:\n  ros2_parameters: ctrl.yaml\n")
    done = bar_validate(robot)
    assert done.returncode == 1
    line, column = next(
        (i, t.index("400.0") + 1)
        for i, t in enumerate(ros.read_text().splitlines(), 1)
        if "[400.0" in t
    )
    assert done.stdout.splitlines()[0] == (
        f"{ros}:{line}:{column}: standby_controller.ros__parameters.target_stiffness[0]: "
        "target_stiffness[0] = 400.0 for left_hip_pitch exceeds its stiffness limit 300.0"
    )


BAD_INPUTS = {
    "binary": b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe",
    "nul-byte": b"robot:\n  name: a\x00b\n",
    "latin-1": "robot:\n  name: caf\xe9\n".encode("latin-1"),
    "utf-16": "robot: {}\n".encode("utf-16"),
    "empty": b"",
    "only-comments": b"# nothing\n",
    "yaml-list": b"- robot\n- hardware\n",
    "scalar": b"bar_lite\n",
    "syntax-error": b"robot: [\n",
    "tab-indent": b"robot:\n\tname: x\n",
    "duplicate-key": b"robot: {}\nrobot: {}\n",
    "list-as-key": b"? [a, b]\n: 1\n",
    "numeric-keys": b"1: 2\n3: {4: 5}\n",
    "null-sections": b"robot:\nhardware:\ncontroller_manager:\n",
    "wrong-shapes": b"robot: [1]\nhardware: 3\ncontroller_manager: [x]\n",
    "controllers-wrong-shapes": (b"robot: {name: r, joints: [{name: a, position_limits: [0, 1],"
                                 b" velocity_limit: 1, effort_limit: 1}]}\n"
                                 b"controller_manager:\n  controllers:\n"
                                 b"    a: 1\n    b: {type: 2}\n"
                                 b"    c: {type: bar/StandbyController, params: [1]}\n"
                                 b"    d: {type: bar/StandbyController, params: {joints: a,"
                                 b" pose_segment_0: {x: 1}, pose_segment_9: 3}}\n"
                                 b"    e: {type: bar/DampingController, fallback_controllers: 7}\n"
                                 b"  startup_controllers: nope\n"),
    "deep-nesting": b"robot: " + b"[" * 5000 + b"]" * 5000 + b"\n",
    "huge-integer": b"robot: {name: " + b"9" * 5000 + b"}\n",
    "two-documents": b"robot: {}\n---\nrobot: {}\n",
    "ros-file-missing": b"robot: {name: r, joints: []}\n"
                        b"controller_manager: {ros2_parameters: no.yaml}\n",
    "ros-file-is-dir": b"controller_manager: {ros2_parameters: .}\n",
    "ros-file-empty": b"controller_manager: {ros2_parameters: /dev/null}\n",
    "ros-file-binary": b"controller_manager: {ros2_parameters: /bin/sh}\n",
    "ros-wrong-shapes": (b"controller_manager:\n  ros__parameters:\n    update_rate: x\n"
                         b"    a: {type: 1}\n    b: {fallback_controllers: 2}\n"
                         b"a: 3\nb: {ros__parameters: [1]}\nc: {ros__parameters: {}}\n"),
    "ros-cm-not-a-mapping": b"controller_manager:\n  ros__parameters: [1, 2]\n",
}


@pytest.mark.parametrize("content", BAD_INPUTS.values(), ids=BAD_INPUTS.keys())
def test_bad_input_is_reported_plainly_never_with_a_traceback(tmp_path, content):
    path = tmp_path / "bad.yaml"
    path.write_bytes(content)
    done = bar_validate(path)
    assert done.returncode == 1, done.stdout + done.stderr
    lines = done.stdout.splitlines()
    assert re.fullmatch(rf"{re.escape(str(path))}: \d+ problems?", lines[-1])
    for line in lines[:-1]:
        assert PROBLEM_LINE.match(line), f"problem without FILE:LINE:COLUMN: {line}"


def test_bad_inputs_all_at_once_give_parseable_json_naming_each_file(tmp_path):
    paths = []
    for name, content in BAD_INPUTS.items():
        paths.append(tmp_path / f"{name}.yaml")
        paths[-1].write_bytes(content)
    done = bar_validate("--format", "json", *paths)
    assert done.returncode == 1
    problems = json.loads(done.stdout)
    assert all(set(p) == FIELDS for p in problems)
    assert all(isinstance(p["line"], int) and isinstance(p["column"], int) for p in problems)
    files = {p["file"] for p in problems}
    assert {str(p) for p in paths} - files == set(), "every file has problems"


def test_unreadable_file_exits_2_without_a_traceback(tmp_path):
    path = tmp_path / "secret.yaml"
    path.write_text("robot: {}\n")
    path.chmod(0)
    try:
        done = bar_validate(path)
    finally:
        path.chmod(0o644)
    if done.returncode == 1:  # running as root: the file is readable after all
        pytest.skip("permissions are not enforced for this user")
    assert done.returncode == 2
    assert done.stderr.strip() == f"bar validate: cannot read {path}: permission denied"
