"""A simulated gantry holds a real floating humanoid until a script entry or a rule lets go."""

from __future__ import annotations

from pathlib import Path

import pytest
from robot_models import bar, init, sim

from bar.validation import validate_path


def test_released_in_standby_g1_stands_on_its_own_servo_gains_and_the_plot_says_when(
    menagerie: Path, tmp_path: Path
) -> None:
    # Menagerie's G1 declares position actuators (kp 500, critically damped): bar init takes
    # those gains, and they hold the robot up once the support lets go.
    robot = tmp_path / "g1.yaml"
    init(menagerie / "unitree_g1" / "scene.xml", robot)
    plot = tmp_path / "g1.png"
    ran, summary = sim(robot, "0.3:damp,0.6:load,3.7:release,5.5:quit", "--plot", str(plot))
    assert ran.returncode == 0, ran.stdout
    base = summary["base"]
    assert base["support_released_at_s"] == pytest.approx(3.7, abs=0.01)
    assert base["support_released_by"] == "script"
    assert base["fell"] is False and base["tilt_max_rad"] < 0.1
    assert "support: released at 3.700 s (script)" in ran.stdout
    assert [s["result"] for s in summary["script"]][2] == "support released (script)"
    assert summary["safety_events"] == []
    assert plot.stat().st_size > 0


def test_a_rule_in_the_robot_file_releases_the_support_on_entering_a_state(
    menagerie: Path, tmp_path: Path
) -> None:
    robot = tmp_path / "t1.yaml"
    init(menagerie / "booster_t1" / "scene.xml", robot)
    robot.write_text(robot.read_text().replace("release_on_states: []",
                                               "release_on_states: [stiff]"))
    _, summary = sim(robot, "0.3:damp,0.6:load,0.6:expect_fall,1.0:quit")
    base = summary["base"]
    # stiff is a compound state: entering standby (inside it) releases the support.
    assert base["support_released_at_s"] == pytest.approx(0.6, abs=0.01)
    assert base["support_released_by"] == "entered standby"


def test_bar_validate_names_a_release_state_the_chart_lacks(menagerie: Path,
                                                            tmp_path: Path) -> None:
    robot = tmp_path / "t1.yaml"
    init(menagerie / "booster_t1" / "scene.xml", robot)
    robot.write_text(robot.read_text().replace("release_on_states: []",
                                               "release_on_states: [stiff, walking]"))
    report = validate_path(robot)
    assert len(report.problems) == 1, report.problems
    problem = str(report.problems[0])
    assert "release_on_states[1]" in problem and "'walking' is not a state" in problem
    assert "locomotion" in problem and "standby" in problem  # the chart's states
    checked = bar("validate", str(robot))
    assert checked.returncode == 1 and "walking" in checked.stdout + checked.stderr
