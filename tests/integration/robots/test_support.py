"""A simulated gantry holds a real floating humanoid while it is soft and while standby runs."""

from __future__ import annotations

from pathlib import Path

import pytest
from robot_models import init, run_bar, sim

SHORT = "0.3:damp,0.6:load,3.8:quit"
"""Soft, damping, standby (3 s), quit: the bring-up, cheaply."""


# Apptronik Apollo passes too, but costs as much as the rest together (its meshes): it is
# left out of the suite; docs/sim.md lists what was tried.
@pytest.mark.parametrize("model", [
    "menagerie:unitree_g1/scene.xml",
    "menagerie:unitree_h1/scene.xml",
    "menagerie:booster_t1/scene.xml",
    "menagerie:berkeley_humanoid/scene.xml",
    "menagerie:robotis_op3/scene.xml",
    "mjlab:unitree_go1/xmls/go1.xml",
])
def test_a_real_floating_robot_is_held_and_reaches_standby(
    model: str, menagerie: Path, mjlab_robots: Path, tmp_path: Path
) -> None:
    source, _, rel = model.partition(":")
    path = (menagerie if source == "menagerie" else mjlab_robots) / rel
    robot = tmp_path / "robot.yaml"
    made = init(path, robot)
    assert "support: {type: weld" in robot.read_text()
    assert "has no floor" in made.stdout if source == "mjlab" else "no floor" not in made.stdout
    ran, summary = sim(robot, SHORT)
    assert ran.returncode == 0, ran.stdout
    assert [t["to"] for t in summary["transitions"]] == ["damping", "standby", "finished"]
    assert summary["safety_events"] == [], summary["safety_events"]
    assert summary["standby_pose_error_rad"] < 0.1
    base = summary["extra"]["base"]
    assert base["fell"] is False and base["support_released_at_s"] is None
    assert base["tilt_max_rad"] < 0.1


def test_a_script_entry_releases_the_support_and_the_summary_and_plot_say_when(
    menagerie: Path, tmp_path: Path
) -> None:
    robot = tmp_path / "g1.yaml"
    init(menagerie / "unitree_g1" / "scene.xml", robot)
    plot = tmp_path / "g1.png"
    ran, summary = sim(robot, "0.3:damp,0.6:load,3.8:release,4.2:quit", "--plot", str(plot))
    base = summary["extra"]["base"]
    assert base["support_released_at_s"] == pytest.approx(3.8, abs=0.01)
    assert base["support_released_by"] == "script"
    assert "support: released at 3.800 s (script)" in ran.stdout
    assert [s["result"] for s in summary["script"]][2] == "support released (script)"
    assert plot.stat().st_size > 0


def test_a_rule_in_the_robot_file_releases_the_support_on_entering_a_state(
    menagerie: Path, tmp_path: Path
) -> None:
    robot = tmp_path / "t1.yaml"
    init(menagerie / "booster_t1" / "scene.xml", robot)
    robot.write_text(robot.read_text().replace("release_on_states: []",
                                               "release_on_states: [stiff]"))
    _, summary = sim(robot, "0.3:damp,0.6:load,1.0:quit")
    base = summary["extra"]["base"]
    # stiff is a compound state: entering standby (inside it) releases the support.
    assert base["support_released_at_s"] == pytest.approx(0.6, abs=0.01)
    assert base["support_released_by"] == "entered standby"


def test_a_rule_naming_a_state_the_chart_lacks_is_a_clear_error(menagerie: Path,
                                                                 tmp_path: Path) -> None:
    robot = tmp_path / "t1.yaml"
    init(menagerie / "booster_t1" / "scene.xml", robot)
    robot.write_text(robot.read_text().replace("release_on_states: []",
                                               "release_on_states: [walking]"))
    result = run_bar("sim", str(robot), "--quiet", "--script", "0.5:quit")
    assert result.returncode == 1
    assert "release_on_states" in result.stderr and "walking" in result.stderr
    assert "Traceback" not in result.stderr
