"""A floating robot that falls is a safety fault, and the run fails unless a fall was expected."""

from __future__ import annotations

from pathlib import Path

import pytest
from robot_models import init, sim

SOFT_DROP = "0.2:damp,0.3:release,4.0:quit"
"""Let go of a soft robot: nothing holds it up."""


@pytest.fixture(scope="module")
def t1(menagerie: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    robot = tmp_path_factory.mktemp("t1") / "t1.yaml"
    init(menagerie / "booster_t1" / "scene.xml", robot)
    return robot


def test_a_robot_that_falls_faults_and_the_run_fails(t1: Path) -> None:
    ran, summary = sim(t1, SOFT_DROP)
    assert ran.returncode == 1
    assert "the robot fell" in summary["error"] and "expect_fall" in summary["error"]
    base = summary["base"]
    assert base["fell"] is True and base["fall"] and base["fell_at_s"] > 0.3
    assert base["free_fall"] is None
    assert any("fall on base" in e["message"] for e in summary["safety_events"])
    assert summary["final_state"] == "damping", "the fault takes the chart to damping"
    assert summary["sim_time_s"] < 3.5, "the run ends when the fall is seen"
    assert "base: FELL" in ran.stdout


def test_a_fall_the_script_expects_is_reported_but_the_run_succeeds(t1: Path) -> None:
    ran, summary = sim(t1, SOFT_DROP.replace("0.3:release", "0.3:release,0.3:expect_fall"))
    assert ran.returncode == 0, ran.stdout
    base = summary["base"]
    assert base["fell"] is True and base["fall_expected_from_s"] == pytest.approx(0.3)
    assert any("fall on base" in e["message"] for e in summary["safety_events"])
    assert summary["sim_time_s"] > 3.9 and summary["error"] == ""
    assert base["height_min_m"] < 0.5 * base["height_start_m"]


def test_a_robot_file_without_a_floor_is_warned_about_and_its_free_fall_fails_the_run(
    menagerie: Path, tmp_path: Path
) -> None:
    robot = tmp_path / "g1.yaml"
    made = init(menagerie / "unitree_g1" / "g1.xml", robot)  # the robot alone, no scene
    assert "has no floor" in made.stdout and "scene.xml" in made.stdout
    # Even an expected fall: falling through empty space is never a success.
    ran, summary = sim(robot, "0.3:damp,0.6:release,0.6:expect_fall,5.0:quit")
    assert ran.returncode == 1
    assert "free fall" in summary["error"] and "no floor" in summary["error"]
    base = summary["base"]
    assert base["fell"] is True and base["free_fall"]
    assert summary["sim_time_s"] < 4.0, "the run ends when the fall is seen"
    assert summary["standby_pose_error_rad"] is None
