"""load_validated: the one validate-then-run guard every command that runs a robot file uses."""

from __future__ import annotations

from pathlib import Path

import pytest

from bar.cli.main import main
from bar.errors import ConfigError
from bar.validation import load_validated, validate_path

from .helpers import BAR_LITE, BAR_LITE_ROS2, SMALL_ROBOT

ROOT = Path(__file__).resolve().parents[3]


def test_a_valid_robot_file_comes_back_with_its_chart() -> None:
    validated = load_validated(BAR_LITE)
    assert validated.loaded.path == BAR_LITE
    assert {"zero_torque", "standby"} <= set(validated.chart.states)


def test_a_robot_file_whose_chart_is_missing_is_refused_at_the_statechart_key(
    tmp_path: Path,
) -> None:
    # validate_path leaves the robot loaded here (only the chart failed); the guard must not
    # let a command run it.
    robot = tmp_path / "robot.yaml"
    robot.write_text(SMALL_ROBOT)
    report = validate_path(robot)
    assert report.loaded is not None and report.problems
    with pytest.raises(ConfigError) as info:
        load_validated(robot)
    [problem] = info.value.problems
    assert problem.path == "mode_manager.statechart"
    assert "does not exist" in problem.message


def test_every_problem_of_a_broken_file_is_raised_together(tmp_path: Path) -> None:
    robot = tmp_path / "robot.yaml"
    robot.write_text(SMALL_ROBOT.replace("name: tiny", "name: tiny\n  colour: red")
                     .replace("bar/ZeroTorqueController", "bar/ZeroTorqueControler"))
    with pytest.raises(ConfigError) as info:
        load_validated(robot)
    messages = [p.message for p in info.value.problems]
    assert any("unknown key 'colour'" in m for m in messages)
    assert any("did you mean 'bar/ZeroTorqueController'" in m for m in messages)


@pytest.mark.parametrize("path", [ROOT / "statecharts/mode_manager.yaml", BAR_LITE_ROS2],
                         ids=["statechart", "ros2-parameters"])
def test_a_file_validate_passes_but_that_runs_nothing_is_refused_by_name(path: Path) -> None:
    assert validate_path(path).ok
    with pytest.raises(ConfigError, match="is not a robot file"):
        load_validated(path)


def test_a_command_given_a_statechart_says_so_without_a_traceback(
    capsys: pytest.CaptureFixture[str],
) -> None:
    chart = str(ROOT / "statecharts/mode_manager.yaml")
    assert main(["demo", chart]) == 1
    err = capsys.readouterr().err
    assert f"bar demo: error: {chart} is not a robot file" in err
    assert "Traceback" not in err
