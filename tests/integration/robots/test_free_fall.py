"""A floating robot without a floor under it falls freely: that is a failure, not a success."""

from __future__ import annotations

from pathlib import Path

from robot_models import init, sim


def test_a_robot_file_without_a_floor_is_warned_about_and_its_free_fall_fails_the_run(
    menagerie: Path, tmp_path: Path
) -> None:
    robot = tmp_path / "g1.yaml"
    made = init(menagerie / "unitree_g1" / "g1.xml", robot)  # the robot alone, no scene
    assert "has no floor" in made.stdout and "scene.xml" in made.stdout
    ran, summary = sim(robot, "0.3:damp,0.6:release,5.0:quit")
    assert ran.returncode == 1
    assert "free fall" in summary["error"] and "no floor" in summary["error"]
    base = summary["extra"]["base"]
    assert base["fell"] is True and base["free_fall"]
    assert summary["sim_time_s"] < 4.0, "the run ends when the fall is seen"
    assert summary["standby_pose_error_rad"] is None

