"""One `bar validate` run reports the robot file's problems and its chart's together."""

from __future__ import annotations

from pathlib import Path

from bar.validation import validate_path

ROOT = Path(__file__).resolve().parents[2]


def test_a_broken_robot_file_still_gets_its_chart_checked(tmp_path: Path) -> None:
    robot = (ROOT / "configs/bar_lite.yaml").read_text()
    robot = robot.replace("pose_segment_1: [0, 0, 0, 0, 0, 0,", "pose_segment_1: [0, 0, 0, 0, 0,")
    model = f"model: {ROOT}/configs/models/bar_lite.xml"
    robot = robot.replace("model: models/bar_lite.xml", model)
    robot = robot.replace("hardware:", "mode_manager:\n  statechart: chart.yaml\n\nhardware:", 1)
    (tmp_path / "robot.yaml").write_text(robot)
    chart = (ROOT / "statecharts/mode_manager.yaml").read_text().replace(
        "{event: safety_fault, source: stiff,", "{event: safety_fault, source: [standby, remote],")
    (tmp_path / "chart.yaml").write_text(chart)

    problems = validate_path(tmp_path / "robot.yaml").problems

    messages = [p.message for p in problems]
    assert "pose_segment_1 has 22 values; joints has 23" in messages
    assert any("stiff state locomotion has no safety-fault edge" in m for m in messages)
    chart_problem = next(p for p in problems if "locomotion" in p.message)
    assert chart_problem.location is not None
    assert chart_problem.location.file.endswith("chart.yaml")
